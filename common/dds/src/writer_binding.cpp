#include "semvs/dds/writer_binding.h"

#include "semvs/common/log.h"
#include "semvs/dds/identity.h"

namespace semvs::dds {

bool SameWriterProcess(const std::string& a, const std::string& b) {
  if (a.size() != 24 || b.size() != 24) return false;
  const bool fast_dds = a.compare(0, 4, "010f") == 0 && b.compare(0, 4, "010f") == 0;
  return fast_dds ? a.compare(0, 16, b, 0, 16) == 0 : a == b;
}

WriterBinding::WriterBinding(HealthMonitor& health, std::string service, std::string what, bool strict)
    : health_(health), service_(std::move(service)), what_(std::move(what)), strict_(strict) {}

bool WriterBinding::Accept(const SampleInfo& info) { return AcceptWriter(WriterPrefixOf(info.publication_handle)); }

bool WriterBinding::AcceptWriter(const std::string& writer_prefix) {
  const std::string bound = health_.BoundWriter(service_);
  const bool ok = bound.empty() ? !strict_ : SameWriterProcess(bound, writer_prefix);
  if (ok) {
    ++accepted_;
    return true;
  }
  const uint64_t n = ++ignored_;
  {
    std::lock_guard<std::mutex> lock(mu_);
    last_refused_ = writer_prefix;
  }
  if (n == 1 || n % 100 == 0)
    spdlog::warn("{}: ignored {} sample(s) from writer {} — not '{}' ({})", what_, n, writer_prefix, service_,
                 bound.empty() ? "no writer bound yet" : "bound to " + bound);
  return false;
}

std::string WriterBinding::Describe() const {
  const uint64_t n = ignored_.load();
  if (n == 0) return "";
  std::lock_guard<std::mutex> lock(mu_);
  return what_ + ": " + std::to_string(n) + " ignored from other writers (last " + last_refused_ + ")";
}

}  // namespace semvs::dds
