#include "semvs/bridges/gcs_protocol.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "semvs/common/pose.h"

namespace semvs::bridges {

std::string AxisCommand(const std::string& mnemonic, const std::vector<std::string>& axes,
                        const std::vector<double>& values) {
  SEMVS_DEMAND(axes.size() == values.size(), "one value per axis");
  std::string line = mnemonic;
  char buf[64];
  for (size_t i = 0; i < axes.size(); ++i) {
    std::snprintf(buf, sizeof buf, " %s %.7f", axes[i].c_str(), values[i]);
    line += buf;
  }
  return line;
}

std::string AxisFlags(const std::string& mnemonic, const std::vector<std::string>& axes, int value) {
  std::string line = mnemonic;
  for (const std::string& a : axes) line += " " + a + " " + std::to_string(value);
  return line;
}

std::string AxisList(const std::string& mnemonic, const std::vector<std::string>& axes) {
  std::string line = mnemonic;
  for (const std::string& a : axes) line += " " + a;
  return line;
}

bool ReplyComplete(const std::string& buffer) {
  const size_t n = buffer.size();
  if (n == 0 || buffer[n - 1] != '\n') return false;
  return n == 1 || buffer[n - 2] != ' ';
}

namespace {

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\r' || s[b] == '\n' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\r' || s[e - 1] == '\n' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}

bool ParseDouble(const std::string& text, double* out) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *out = std::strtod(t.c_str(), &end);
  return errno == 0 && end == t.c_str() + t.size() && std::isfinite(*out);
}

}  // namespace

Result<std::map<std::string, double>> ParseAxisValues(const std::string& reply) {
  std::map<std::string, double> out;
  std::istringstream in(reply);
  std::string line;
  while (std::getline(in, line)) {
    line = Trim(line);
    if (line.empty()) continue;
    const size_t eq = line.find('=');
    if (eq == std::string::npos || eq == 0)
      return Status(StatusCode::kFailed, "malformed GCS reply line '" + line + "' (expected AXIS=value)");
    double v = 0;
    if (!ParseDouble(line.substr(eq + 1), &v))
      return Status(StatusCode::kFailed, "GCS reply line '" + line + "' has no finite number");
    out[Trim(line.substr(0, eq))] = v;
  }
  return out;
}

Result<std::vector<double>> ValuesOf(const std::string& reply, const std::vector<std::string>& axes) {
  auto parsed = ParseAxisValues(reply);
  if (!parsed.ok()) return parsed.status();
  std::vector<double> v;
  for (const std::string& a : axes) {
    auto it = parsed->find(a);
    if (it == parsed->end()) return Status(StatusCode::kFailed, "GCS reply lacks axis " + a + ": '" + Trim(reply) + "'");
    v.push_back(it->second);
  }
  return v;
}

Result<unsigned> ParseHexMask(const std::string& reply) {
  std::string t = Trim(reply);
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) t = t.substr(2);
  if (t.empty() || t.size() > 8) return Status(StatusCode::kFailed, "bad #5 reply '" + Trim(reply) + "'");
  char* end = nullptr;
  const unsigned long v = std::strtoul(t.c_str(), &end, 16);
  if (end != t.c_str() + t.size()) return Status(StatusCode::kFailed, "bad #5 reply '" + Trim(reply) + "'");
  return static_cast<unsigned>(v);
}

Result<int> ParseInt(const std::string& reply) {
  const std::string t = Trim(reply);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(t.c_str(), &end, 10);
  if (t.empty() || errno != 0 || end != t.c_str() + t.size())
    return Status(StatusCode::kFailed, "expected an integer, got '" + t + "'");
  return static_cast<int>(v);
}

std::string GcsErrorText(int code) {
  // Our own wording of the codes in PI's GCS error table that a hexapod
  // controller reports in the situations this bridge meets.
  switch (code) {
    case 0: return "no error";
    case 1: return "parameter syntax error";
    case 2: return "unknown command";
    case 3: return "command too long";
    case 5: return "move refused: axis not referenced or servo off";
    case 7: return "position out of limits";
    case 8: return "velocity out of limits";
    case 9: return "pivot point cannot be set now";
    case 10: return "motion stopped by a stop command";
    case 15: return "invalid axis identifier";
    case 17: return "parameter out of range";
    case 23: return "illegal axis";
    case 24: return "wrong number of parameters";
    case 25: return "invalid number";
    case 26: return "parameter missing";
    case 45: return "referencing failed";
    case 93: return "command not allowed while the axis is moving";
    case 215: return "connection possibly broken";
    case 216: return "on a limit switch";
    case 217: return "a strut stopped unexpectedly";
    case 500: return "emergency stop button active";
    case 503: return "collision switch active";
    case 504: return "following error";
    case 536: return "hexapod in motion";
    case 555: return "unknown error";
    default: return "controller error";
  }
}

std::string DescribeGcsError(int code) {
  return "controller error " + std::to_string(code) + " (" + GcsErrorText(code) + ")";
}

std::vector<double> ToControllerUnits(const stage::Coords& q) {
  std::vector<double> v(stage::kNumAxes);
  for (int i = 0; i < stage::kNumAxes; ++i) v[i] = stage::IsLinearAxis(i) ? q[i] * 1e-3 : q[i] * kRadToDeg;
  return v;
}

stage::Coords FromControllerUnits(const std::vector<double>& v) {
  SEMVS_DEMAND(v.size() == static_cast<size_t>(stage::kNumAxes), "six controller values");
  stage::Coords q;
  for (int i = 0; i < stage::kNumAxes; ++i) q[i] = stage::IsLinearAxis(i) ? v[i] * 1e3 : v[i] * kDegToRad;
  return q;
}

}  // namespace semvs::bridges
