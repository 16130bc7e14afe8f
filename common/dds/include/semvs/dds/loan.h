#pragma once
// Loaned samples of plain types (zero-copy on one host, Fast DDS data
// sharing). A WriterLoan is a sample in the writer's shared pool: fill it in
// place, then Write() it; dropped unwritten, it goes back to the pool. A
// ReaderLoan is a sample taken in place from the writer's pool: read it while
// the ReaderLoan lives; its destructor returns the loan.
//
// Contract: nothing may keep a pointer into a loaned sample after its loan is
// returned. Under AddressSanitizer the returned sample's bytes are poisoned
// in this process, so such a use is reported as use-after-poison (the
// LoanUseAfterReturn test checks that it is). With data sharing a reader that
// holds a sample longer than the writer's history lasts can see it
// overwritten: `still_valid()` says whether it was (check after processing).
//
// Alignment: Fast DDS 2.9 places a loaned sample right after the 4-byte CDR
// representation header of its payload buffer, so a loan is only 4-byte
// aligned while a T holding uint64 or double needs 8 (UBSan: "misaligned
// address"). Loans therefore hand out raw bytes(), never a T& or T*: copy
// multi-byte members in and out bytewise (see LoadPlainInfo/StorePlainInfo).
#include <fastdds/dds/core/LoanableSequence.hpp>

#include <memory>
#include <optional>
#include <utility>

#include "semvs/dds/participant.h"

#if defined(__SANITIZE_ADDRESS__)
#define SEMVS_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SEMVS_ASAN 1
#endif
#endif
#if defined(SEMVS_ASAN)
#include <sanitizer/asan_interface.h>
#endif

namespace semvs::dds {

// Marks `bytes` at `p` unusable (ASan builds) or usable again; no-ops otherwise.
inline void PoisonLoanedBytes(const void* p, size_t bytes) {
#if defined(SEMVS_ASAN)
  ASAN_POISON_MEMORY_REGION(p, bytes);
#else
  (void)p;
  (void)bytes;
#endif
}
inline void UnpoisonLoanedBytes(const void* p, size_t bytes) {
#if defined(SEMVS_ASAN)
  ASAN_UNPOISON_MEMORY_REGION(p, bytes);
#else
  (void)p;
  (void)bytes;
#endif
}
constexpr bool kLoanPoisoning =
#if defined(SEMVS_ASAN)
    true;
#else
    false;
#endif

// A sample loaned from a writer's pool (move-only).
template <typename T>
class WriterLoan {
 public:
  WriterLoan(fdds::DataWriter* w, void* sample) : writer_(w), sample_(sample) {}
  WriterLoan(WriterLoan&& o) noexcept : writer_(o.writer_), sample_(std::exchange(o.sample_, nullptr)) {}
  WriterLoan& operator=(WriterLoan&&) = delete;
  WriterLoan(const WriterLoan&) = delete;
  ~WriterLoan() { Discard(); }

  // The sample's bytes (only 4-byte aligned: see the header comment).
  void* bytes() { return sample_; }
  // Publishes the sample; the loan is spent either way. False when refused.
  bool Write() {
    void* s = std::exchange(sample_, nullptr);
    if (writer_->write(s)) return true;
    writer_->discard_loan(s);  // harmless when the writer already took it back
    return false;
  }

 private:
  void Discard() {
    if (!sample_) return;
    void* s = std::exchange(sample_, nullptr);
    writer_->discard_loan(s);
  }
  fdds::DataWriter* writer_;
  void* sample_;
};

// Loans an uninitialised sample; nullopt when the pool is exhausted or the
// type cannot be loaned (not plain).
template <typename T>
std::optional<WriterLoan<T>> LoanSample(Writer<T>& w) {
  void* s = nullptr;
  if (w.raw()->loan_sample(s, fdds::DataWriter::LoanInitializationKind::NO_LOAN_INITIALIZATION) !=
      eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
    return std::nullopt;
  UnpoisonLoanedBytes(s, sizeof(T));  // a reader in this process may have poisoned it when it returned it
  return WriterLoan<T>(w.raw(), s);
}

// One sample taken in place from the reader (move-only).
template <typename T>
class ReaderLoan {
 public:
  explicit ReaderLoan(fdds::DataReader* r) : reader_(r), held_(std::make_unique<Held>()) {}
  ReaderLoan(ReaderLoan&&) noexcept = default;
  ReaderLoan& operator=(ReaderLoan&&) = delete;
  ReaderLoan(const ReaderLoan&) = delete;
  ~ReaderLoan() { Return(); }

  // Takes one sample; false when none is left (the loan then holds nothing).
  bool Take() {
    Return();
    if (reader_->take(held_->data, held_->infos, 1) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      return false;
    if (held_->data.length() == 0) return false;
    held_->taken = true;
    UnpoisonLoanedBytes(bytes(), sizeof(T));
    return true;
  }
  bool has_sample() const { return held_ && held_->taken; }
  // The taken sample's bytes (only 4-byte aligned: see the header comment).
  const void* bytes() const { return held_->data.buffer()[0]; }
  const SampleInfo& info() const { return held_->infos[0]; }
  // False when the writer reused the sample's memory while it was held.
  bool still_valid() const { return has_sample() && reader_->is_sample_valid(bytes(), &held_->infos[0]); }
  // Gives the sample back to the middleware; later reads of it are bugs
  // (reported by ASan builds).
  void Return() {
    if (!has_sample()) return;
    PoisonLoanedBytes(bytes(), sizeof(T));
    held_->taken = false;
    reader_->return_loan(held_->data, held_->infos);
  }

 private:
  struct Held {
    fdds::LoanableSequence<T> data;
    fdds::SampleInfoSeq infos;
    bool taken = false;
  };
  fdds::DataReader* reader_;
  std::unique_ptr<Held> held_;
};

}  // namespace semvs::dds
