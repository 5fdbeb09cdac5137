#include "common/json_io.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include "common/atomic_write.h"
#include "common/errors.h"
#include "common/fast_json_parse.h"
#include "common/sha256.h"
#include "common/version.h"

namespace xparam {
namespace {

bool is_scalar_array(const json& j) {
  if (!j.is_array()) return false;
  for (const auto& e : j)
    if (e.is_structured()) return false;
  return true;
}

// An array of numbers, or of short arrays of scalars ([x,y,z] triples), stays on one line
// (for long ones, one element a line would make 20k-line files; one line is what tools diff).
bool inline_array(const json& j) {
  if (!j.is_array()) return false;
  if (is_scalar_array(j)) return true;
  for (const auto& e : j)
    if (!is_scalar_array(e) || e.size() > 4) return false;
  return true;
}

void emit(const json& j, int indent, std::string& out) {
  const std::string pad(static_cast<size_t>(indent), ' ');
  const std::string pad2(static_cast<size_t>(indent + 2), ' ');
  if (j.is_object()) {
    if (j.empty()) {
      out += "{}";
      return;
    }
    out += "{\n";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) out += ",\n";
      first = false;
      out += pad2 + json(it.key()).dump() + ": ";
      emit(it.value(), indent + 2, out);
    }
    out += "\n" + pad + "}";
  } else if (j.is_array()) {
    if (j.empty()) {
      out += "[]";
      return;
    }
    if (inline_array(j)) {
      out += j.dump();
      return;
    }
    out += "[\n";
    bool first = true;
    for (const auto& e : j) {
      if (!first) out += ",\n";
      first = false;
      out += pad2;
      emit(e, indent + 2, out);
    }
    out += "\n" + pad + "]";
  } else {
    out += j.dump();
  }
}

// At most `max` characters of `s` for a one-line message, anything but printable ASCII as '?'.
std::string printable(const std::string& s, size_t max) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > max) out += "...";
  return out;
}

}  // namespace

const char* xparam_version() { return XPARAM_VERSION; }

std::string schema_tag(const std::string& kind, int major) {
  return "xparam." + kind + "/" + std::to_string(major);
}

json parse_json_document(const std::string& text, const std::string& path, const std::string& kind,
                         int max_major) {
  if (text.empty()) throw InvalidInputError(path, "file is empty");
  json doc;
  try {
    // The plain documents the stages write take the fast path; anything else, including every
    // malformed text, goes to nlohmann's parser for the canonical result or error.
    if (!try_parse_json_fast(text, doc)) doc = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InvalidInputError(path, "not valid JSON (byte " + std::to_string(e.byte) +
                                      "): truncated or malformed");
  } catch (const json::exception& e) {
    // E.g. out_of_range.406: a number too large for a double ("1e400"). The message quotes
    // the literal; keep it on one line whatever it holds.
    std::string what = e.what();
    for (char& c : what)
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
    throw InvalidInputError(path, "not valid JSON: " + what.substr(0, 200));
  }
  if (!doc.is_object()) throw InvalidInputError(path, "expected a JSON object at top level");
  auto it = doc.find("schema");
  if (it == doc.end() || !it->is_string())
    throw InvalidInputError(path, "missing \"schema\" field (expected \"" +
                                      schema_tag(kind, max_major) + "\")");
  const std::string tag = it->get<std::string>();
  // "xparam.<kind>/<major>", kind [a-z_]+, major [0-9]+ (parsed by hand: std::regex recurses
  // once per character and overflows the stack on a long tag).
  const std::string shown = printable(tag, 60);
  const std::string prefix = "xparam.";
  const size_t slash = tag.find('/');
  const bool well_formed = tag.compare(0, prefix.size(), prefix) == 0 &&
                           slash != std::string::npos && slash > prefix.size() &&
                           slash + 1 < tag.size() &&
                           std::all_of(tag.begin() + static_cast<long>(prefix.size()),
                                       tag.begin() + static_cast<long>(slash),
                                       [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; }) &&
                           std::all_of(tag.begin() + static_cast<long>(slash) + 1, tag.end(),
                                       [](char c) { return c >= '0' && c <= '9'; });
  if (!well_formed) throw InvalidInputError(path, "unrecognised schema tag \"" + shown + "\"");
  const std::string tag_kind = tag.substr(prefix.size(), slash - prefix.size());
  const std::string digits = tag.substr(slash + 1);
  if (tag_kind != kind)
    throw InvalidInputError(path, "is a \"" + printable(tag_kind, 40) + "\" document, expected \"" +
                                      kind + "\" (schema " + schema_tag(kind, max_major) + ")");
  long major = 0;
  try {
    major = std::stol(digits);
  } catch (...) {
    throw InvalidInputError(path, "schema version out of range in \"" + shown + "\"");
  }
  if (major > max_major)
    throw InvalidInputError(path, "schema " + shown + " is newer than this build supports (" +
                                      schema_tag(kind, max_major) + "); upgrade xparam");
  if (major < 1) throw InvalidInputError(path, "schema version must be >= 1 in \"" + shown + "\"");
  return doc;
}

json read_json_document(const std::string& path, const std::string& kind, int max_major) {
  return parse_json_document(read_file(path), path, kind, max_major);
}

std::string format_json(const json& doc) {
  std::string out;
  emit(doc, 0, out);
  out += "\n";
  return out;
}

void write_json_document(const std::string& path, const json& doc) {
  write_file_atomic(path, format_json(doc));
}

Provenance::Provenance(std::string tool, json parameters)
    : tool_(std::move(tool)), parameters_(std::move(parameters)) {}

void Provenance::add_input(const std::string& role, const std::string& path) {
  add_input(role, path, sha256_file(path));
}

void Provenance::add_input(const std::string& role, const std::string& path,
                           const std::string& sha256) {
  inputs_.push_back({{"role", role}, {"path", path}, {"sha256", sha256}});
}

void Provenance::add_repair(const std::string& role, const json& report) {
  repairs_[role] = report;
}

json Provenance::to_json() const {
  json j = {{"tool", tool_},
            {"version", xparam_version()},
            {"parameters", parameters_},
            {"inputs", inputs_}};
  if (!repairs_.empty()) j["repairs"] = repairs_;
  for (auto it = extra_.begin(); it != extra_.end(); ++it) j[it.key()] = it.value();
  return j;
}

std::string provenance_input_hash(const json& doc, const std::string& role) {
  auto p = doc.find("provenance");
  if (p == doc.end() || !p->is_object()) return "";
  auto in = p->find("inputs");
  if (in == p->end() || !in->is_array()) return "";
  for (const auto& e : *in)
    if (e.is_object() && e.value("role", "") == role) return e.value("sha256", "");
  return "";
}

void require_made_from(const json& doc, const std::string& doc_path, const std::string& role,
                       const std::string& input_path, const std::string& sha256) {
  std::string recorded = provenance_input_hash(doc, role);
  if (!recorded.empty() && recorded != sha256)
    throw InvalidInputError(doc_path, "was made from a different " + role + " than " +
                                          input_path + " (SHA-256 differs)");
}

const json& require_field(const json& doc, const std::string& doc_path, const std::string& field) {
  auto it = doc.find(field);
  if (it == doc.end()) throw InvalidInputError(doc_path, "missing field \"" + field + "\"");
  return *it;
}

const json& require_array(const json& doc, const std::string& doc_path, const std::string& field) {
  const json& j = require_field(doc, doc_path, field);
  if (!j.is_array()) throw InvalidInputError(doc_path, "field \"" + field + "\" must be an array");
  return j;
}

int json_int(const json& j) {
  constexpr int kMin = std::numeric_limits<int>::min(), kMax = std::numeric_limits<int>::max();
  if (j.is_number_unsigned()) {
    const uint64_t u = j.get<uint64_t>();
    if (u <= static_cast<uint64_t>(kMax)) return static_cast<int>(u);
  } else if (j.is_number_integer()) {
    const int64_t v = j.get<int64_t>();
    if (v >= kMin && v <= kMax) return static_cast<int>(v);
  } else if (j.is_number_float()) {
    const double d = j.get<double>();
    if (d == std::floor(d) && d >= kMin && d <= kMax) return static_cast<int>(d);
  } else {
    throw JsonValueError(std::string("expected an integer, got ") + j.type_name());
  }
  throw JsonValueError("expected an integer in int range, got " + j.dump().substr(0, 40));
}

std::vector<int> json_ints(const json& j) {
  if (!j.is_array())
    throw JsonValueError(std::string("expected an array of integers, got ") + j.type_name());
  std::vector<int> out;
  out.reserve(j.size());
  for (const auto& e : j) out.push_back(json_int(e));
  return out;
}

int json_int_value(const json& obj, const char* key, int fallback) {
  if (!obj.is_object())
    throw JsonValueError(std::string("expected an object with \"") + key + "\", got " +
                         obj.type_name());
  const auto it = obj.find(key);
  return it == obj.end() ? fallback : json_int(*it);
}

}  // namespace xparam
