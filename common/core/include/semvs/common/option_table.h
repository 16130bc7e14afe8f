#pragma once
// A service's options declared once. One table per options struct names each
// key, its member, what values it allows and what it means; the same table
// rejects unknown (or repeated) keys, reads a YAML mapping, validates every
// field (defaults included), prints `--help` and the Markdown table that
// docs/<service>.md carries (tests/options checks the two agree).
//
//   const OptionTable<Opts>& Table() {
//     static const auto t = OptionTable<Opts>("tracker config")
//         .Add("pyramid_levels", &Opts::pyramid_levels, InRange(1, 5), "levels of the image pyramid")
//         .Add("use_dfd_depth", &Opts::use_dfd_depth, "fuse the dfd service's depth");
//     return t;
//   }
//   Opts o = Table().Parse(node);   // throws InputError naming the key
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "semvs/common/check.h"
#include "semvs/common/yaml_options.h"

namespace semvs {

// A bound as text: whole numbers in full (1000000, not 1e+06), others as %g.
inline std::string BoundText(double v) {
  std::ostringstream s;
  if (std::abs(v) < 1e15 && v == std::floor(v)) s << static_cast<long long>(v);
  else s << v;
  return s.str();
}

// The values a number may take, with the text shown in help and docs.
struct Allowed {
  std::string text;
  std::function<bool(double)> ok;
};
inline Allowed AnyNumber() { return {"any", [](double) { return true; }}; }
inline Allowed InRange(double lo, double hi) {  // lo ≤ v ≤ hi
  std::ostringstream s;
  s << BoundText(lo) << " .. " << BoundText(hi);
  return {s.str(), [lo, hi](double v) { return v >= lo && v <= hi; }};
}
inline Allowed Above(double lo) {  // v > lo
  std::ostringstream s;
  s << "> " << BoundText(lo);
  return {s.str(), [lo](double v) { return v > lo; }};
}
inline Allowed AtLeast(double lo) {  // v ≥ lo
  std::ostringstream s;
  s << ">= " << BoundText(lo);
  return {s.str(), [lo](double v) { return v >= lo; }};
}
inline Allowed OpenClosed(double lo, double hi) {  // lo < v ≤ hi
  std::ostringstream s;
  s << "(" << BoundText(lo) << ", " << BoundText(hi) << "]";
  return {s.str(), [lo, hi](double v) { return v > lo && v <= hi; }};
}
inline Allowed ClosedOpen(double lo, double hi) {  // lo ≤ v < hi
  std::ostringstream s;
  s << "[" << BoundText(lo) << ", " << BoundText(hi) << ")";
  return {s.str(), [lo, hi](double v) { return v >= lo && v < hi; }};
}
// A duration in seconds that a millisecond cast can hold (CheckDuration's rule).
inline Allowed Seconds(double max_s = 7 * 24 * 3600.0) { return OpenClosed(0, max_s); }

// The names a string may take.
struct OneOf {
  std::vector<std::string> names;
};

// What tests/options compares with a service's docs page: the Markdown of
// its option tables, between the markers in `doc_path` (from the source root).
struct OptionDoc {
  std::string service;
  std::string doc_path;
  std::string markdown;
};

namespace option_detail {
inline std::string Show(bool v) { return v ? "true" : "false"; }
inline std::string Show(const std::string& v) { return v.empty() ? "\"\"" : v; }
template <typename V>
std::string Show(const V& v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
inline std::string Join(const std::vector<std::string>& names, const char* sep) {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? sep : "") + names[i];
  return out;
}
}  // namespace option_detail

template <typename T>
class OptionTable {
 public:
  struct Row {  // one line of help / docs
    std::string key, value, allowed, doc;
  };
  struct Spec {
    std::string key, allowed, doc;
    std::function<void(const YAML::Node&, T*)> read;
    std::function<std::string(const T&)> check;  // "" when the field is valid, else why
    std::function<std::string(const T&)> show;
    std::function<std::vector<Row>(const T&)> rows;  // a section's rows; empty: the one row of this spec
  };

  explicit OptionTable(std::string where) : where_(std::move(where)) {}

  // A number (int, unsigned, double): finite and within `allowed`.
  template <typename V, std::enable_if_t<std::is_arithmetic_v<V> && !std::is_same_v<V, bool>, int> = 0>
  OptionTable&& Add(const char* key, V T::*member, Allowed allowed, std::string doc) && {
    Spec s{key, allowed.text, std::move(doc), Reader(key, member), {}, Shower(member)};
    s.check = [key = std::string(key), member, allowed](const T& o) -> std::string {
      const double v = static_cast<double>(o.*member);
      if (std::isfinite(v) && allowed.ok(v)) return "";
      return key + " must be " + allowed.text + ", not " + option_detail::Show(o.*member);
    };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // A flag.
  OptionTable&& Add(const char* key, bool T::*member, std::string doc) && {
    specs_.push_back({key, "true | false", std::move(doc), Reader(key, member),
                      [](const T&) { return std::string(); }, Shower(member)});
    return std::move(*this);
  }
  // A name out of a fixed set.
  OptionTable&& Add(const char* key, std::string T::*member, OneOf names, std::string doc) && {
    Spec s{key, option_detail::Join(names.names, " | "), std::move(doc), Reader(key, member), {}, Shower(member)};
    s.check = [key = std::string(key), member, names](const T& o) -> std::string {
      for (const auto& n : names.names)
        if (o.*member == n) return "";
      return key + " must be one of " + option_detail::Join(names.names, ", ") + ", not '" + o.*member + "'";
    };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // Free text (a name, a path); `allowed` says what it must be, `check`
  // returns "" or why a value is refused.
  OptionTable&& Add(const char* key, std::string T::*member, std::string allowed,
                    std::function<std::string(const std::string&)> check, std::string doc) && {
    Spec s{key, std::move(allowed), std::move(doc), Reader(key, member), {}, Shower(member)};
    s.check = [member, check](const T& o) { return check ? check(o.*member) : std::string(); };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // A number kept elsewhere than a direct member, or in other units: `ref`
  // reaches the field, which holds the YAML value × `scale` (deg → rad: π/180).
  template <typename V>
  OptionTable&& AddVia(const char* key, std::function<V&(T&)> ref, Allowed allowed, std::string doc,
                       double scale = 1.0) && {
    auto get = [ref, scale](const T& o) { return static_cast<double>(ref(const_cast<T&>(o))) / scale; };
    Spec s{key, allowed.text, std::move(doc), {}, {}, {}, {}};
    s.read = [key = std::string(key), ref, scale](const YAML::Node& n, T* o) {
      if (!n || !n[key]) return;
      double v = 0;
      ReadOpt(n, key.c_str(), &v);
      const double scaled = v * scale;
      // An integral field cannot hold every double: casting one outside its
      // range is undefined (fuzz target option_tables), so it is refused here.
      if constexpr (std::is_integral_v<V>) {
        SEMVS_THROW_UNLESS(std::isfinite(scaled) && scaled >= static_cast<double>(std::numeric_limits<V>::lowest()) &&
                               scaled < static_cast<double>(std::numeric_limits<V>::max()),
                           key << ": " << v << " is out of range");
      }
      ref(*o) = static_cast<V>(scaled);
    };
    s.check = [key = std::string(key), get, allowed](const T& o) -> std::string {
      const double v = get(o);
      if (std::isfinite(v) && allowed.ok(v)) return "";
      return key + " must be " + allowed.text + ", not " + option_detail::Show(v);
    };
    s.show = [get](const T& o) { return option_detail::Show(get(o)); };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // Anything else (a list, a mapping of ranges): `read` gets the key's node
  // when present and throws InputError on a bad value; checks go in a Rule.
  // A YAML error inside `read` (a scalar where it wants a list...) becomes an
  // InputError naming the key (it escaped as YAML::Exception: fuzz target
  // option_tables).
  OptionTable&& AddCustom(const char* key, std::string allowed, std::string doc,
                          std::function<void(const YAML::Node&, T*)> read, std::function<std::string(const T&)> show) && {
    Spec s{key, std::move(allowed), std::move(doc), {}, [](const T&) { return std::string(); }, std::move(show), {}};
    s.read = [key = std::string(key), read, where = where_](const YAML::Node& n, T* o) {
      if (!n || !n[key]) return;
      try {
        read(n[key], o);
      } catch (const YAML::Exception& e) {
        SEMVS_THROW_UNLESS(false, where << ": option '" << key << "': " << e.what());
      }
    };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // A nested mapping (`key: {sub: value}`) read by its own table; checked
  // only while `active` holds (e.g. the backend that uses it is chosen).
  template <typename S>
  OptionTable&& Section(const char* key, S T::*member, const OptionTable<S>* sub, std::function<bool(const T&)> active,
                        std::string doc) && {
    Spec s{key, "mapping", std::move(doc), {}, {}, [](const T&) { return std::string("{...}"); }, {}};
    s.read = [key = std::string(key), member, sub, where = where_](const YAML::Node& n, T* o) {
      if (!n || !n[key]) return;
      RejectUnknownKeys(n[key], sub->Keys(), where + ": " + key);
      for (const auto& child : sub->specs()) child.read(n[key], &(o->*member));
    };
    s.check = [key = std::string(key), member, sub, active](const T& o) -> std::string {
      std::string why;
      if (active && !active(o)) return "";
      return sub->Validate(o.*member, &why) ? "" : key + "." + why;
    };
    s.rows = [key = std::string(key), member, sub, doc = s.doc](const T& o) {
      std::vector<Row> out{{key, "", "mapping", doc}};
      for (const auto& r : sub->Rows(o.*member)) out.push_back({key + "." + r.key, r.value, r.allowed, r.doc});
      return out;
    };
    specs_.push_back(std::move(s));
    return std::move(*this);
  }
  // A rule across fields ("" or why), checked after every field's own.
  OptionTable&& Rule(std::function<std::string(const T&)> rule) && {
    rules_.push_back(std::move(rule));
    return std::move(*this);
  }

  // Reads `node` over the defaults of `T{}`; throws InputError naming the
  // first unknown or repeated key, wrongly typed value or refused value.
  T Parse(const YAML::Node& node) const { return ParseOver(node, T{}); }
  T ParseOver(const YAML::Node& node, T out) const {
    out = Read(node, std::move(out));
    std::string why;
    SEMVS_THROW_UNLESS(Validate(out, &why), where_ << ": " << why);
    return out;
  }
  // Reads without the value checks (unknown keys and types still refused):
  // for a caller that applies command-line overrides, then Validate()s.
  T Read(const YAML::Node& node, T out = T{}) const {
    RejectUnknownKeys(node, Keys(), where_);
    for (const auto& s : specs_) s.read(node, &out);
    return out;
  }
  // Every field and rule; the options struct's IsValid.
  bool Validate(const T& o, std::string* why) const {
    for (const auto& s : specs_)
      if (std::string w = s.check(o); !w.empty()) return (why ? (*why = w, false) : false);
    for (const auto& r : rules_)
      if (std::string w = r(o); !w.empty()) return (why ? (*why = w, false) : false);
    return true;
  }

  std::vector<std::string> Keys() const {
    std::vector<std::string> k;
    for (const auto& s : specs_) k.push_back(s.key);
    return k;
  }
  const std::vector<Spec>& specs() const { return specs_; }
  const std::string& where() const { return where_; }

  // `prefix` names a section the table is read under ("sim." for the stage's).
  std::vector<Row> Rows(const T& defaults, const std::string& prefix = "") const {
    std::vector<Row> out;
    for (const auto& s : specs_) {
      if (!s.rows) {
        out.push_back({prefix + s.key, s.show(defaults), s.allowed, s.doc});
        continue;
      }
      for (auto& r : s.rows(defaults)) out.push_back({prefix + r.key, r.value, r.allowed, r.doc});
    }
    return out;
  }
  // | option | default | allowed | meaning | — the block docs/<service>.md carries.
  std::string Markdown(const T& defaults = T{}, const std::string& prefix = "", bool header = true) const {
    std::string out = header ? "| option | default | allowed | meaning |\n|---|---|---|---|\n" : "";
    for (const auto& r : Rows(defaults, prefix))
      out += "| `" + r.key + "` | " + (r.value.empty() ? "" : "`" + r.value + "`") + " | " + Cell(r.allowed) + " | " +
             Cell(r.doc) + " |\n";
    return out;
  }
  // Plain text for `--help`.
  std::string Help(const T& defaults = T{}, const std::string& prefix = "", bool header = true) const {
    std::string out = header ? "Options (YAML keys of --config, or --set key=value; dotted keys for sections):\n" : "";
    for (const auto& r : Rows(defaults, prefix))
      out += "  " + r.key + (r.value.empty() ? "" : " = " + r.value) + "    (allowed: " + r.allowed + ")\n      " + r.doc +
             "\n";
    return out;
  }

 private:
  static std::string Cell(const std::string& text) {  // a '|' would end the Markdown cell
    std::string out;
    for (char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
    return out;
  }
  template <typename V>
  static std::function<void(const YAML::Node&, T*)> Reader(const char* key, V T::*member) {
    return [key = std::string(key), member](const YAML::Node& n, T* o) { ReadOpt(n, key.c_str(), &(o->*member)); };
  }
  template <typename V>
  static std::function<std::string(const T&)> Shower(V T::*member) {
    return [member](const T& o) { return option_detail::Show(o.*member); };
  }

  std::string where_;
  std::vector<Spec> specs_;
  std::vector<std::function<std::string(const T&)>> rules_;
};

}  // namespace semvs
