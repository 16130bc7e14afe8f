// Fuzz target: the hexapod bridge's PI GCS reply parsers (the controller's
// bytes come over TCP: a faulty or hostile controller must give a clear error,
// never a crash). The first byte picks the axes asked for; the rest is the reply.
// Beyond "no crash, no sanitizer report": every value a parser accepts is finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "semvs/bridges/gcs_protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace semvs::bridges;
  if (size == 0) return 0;
  static const std::vector<std::string> kAll = {"X", "Y", "Z", "U", "V", "W"};
  const std::vector<std::string> axes(kAll.begin(), kAll.begin() + 1 + data[0] % 6);
  const std::string reply(reinterpret_cast<const char*>(data + 1), size - 1);
  (void)ReplyComplete(reply);
  if (auto m = ParseAxisValues(reply); m.ok())
    for (const auto& [axis, v] : *m)
      if (!std::isfinite(v)) std::abort();
  if (auto v = ValuesOf(reply, axes); v.ok()) {
    if (v->size() != axes.size()) std::abort();  // one value per axis asked, or an error
    for (double x : *v)
      if (!std::isfinite(x)) std::abort();
    if (v->size() == 6) (void)FromControllerUnits(*v);  // its precondition: six values
  }
  (void)ParseHexMask(reply);
  if (auto i = ParseInt(reply); i.ok()) (void)DescribeGcsError(*i);
  return 0;
}
