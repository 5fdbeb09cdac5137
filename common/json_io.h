// JSON documents with a versioned schema tag and a provenance block.
//
// Every intermediate file carries "schema": "xparam.<kind>/<major>" and "provenance": {tool,
// version, parameters, inputs: [{role, path, sha256}], repairs?}. Readers check the kind and
// refuse a newer major version than they understand.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/errors.h"

namespace xparam {

using json = nlohmann::json;

/// Version string of this build (git describe at configure time).
const char* xparam_version();

/// "xparam.<kind>/<major>".
std::string schema_tag(const std::string& kind, int major);

/// Parses `path` as JSON and checks its "schema" tag is `xparam.<kind>/<m>` with m <= max_major.
/// Throws InvalidInputError naming the file and the problem (not JSON, wrong kind, newer
/// version, missing tag).
json read_json_document(const std::string& path, const std::string& kind, int max_major);

/// Parses `text` (already read from `path`) the same way; for tests and for stdin.
json parse_json_document(const std::string& text, const std::string& path, const std::string& kind,
                         int max_major);

/// Writes `doc` atomically with stable formatting: objects indented, arrays of numbers (and
/// arrays of short numeric arrays) kept on one line, so files stay readable and reruns are
/// byte-identical.
void write_json_document(const std::string& path, const json& doc);
/// The text write_json_document would write.
std::string format_json(const json& doc);

/// Provenance of one output: who made it, with which parameters, from which inputs.
class Provenance {
 public:
  Provenance(std::string tool, json parameters);
  /// Records an input file: its role ("mesh", "source_skeleton", ...), path and SHA-256.
  /// Hashes the file now. Throws InvalidInputError if it cannot be read.
  void add_input(const std::string& role, const std::string& path);
  /// Records an input whose hash is already known.
  void add_input(const std::string& role, const std::string& path, const std::string& sha256);
  /// Records a repair applied to an input (see MeshRepairReport::to_json).
  void add_repair(const std::string& role, const json& report);
  void set_extra(const std::string& key, const json& value) { extra_[key] = value; }
  json to_json() const;

 private:
  std::string tool_;
  json parameters_;
  json inputs_ = json::array();
  json repairs_ = json::object();
  json extra_ = json::object();
};

/// The SHA-256 recorded in `doc`'s provenance for input `role`, or "" if none.
std::string provenance_input_hash(const json& doc, const std::string& role);

/// Checks that `doc` (read from `doc_path`) was made from the file whose SHA-256 is `sha256`
/// in role `role`; throws InvalidInputError(doc_path, "was made from a different <role> than
/// <input_path>") otherwise. Documents without that provenance entry pass.
void require_made_from(const json& doc, const std::string& doc_path, const std::string& role,
                       const std::string& input_path, const std::string& sha256);

/// Typed field access with messages naming the file and the field.
const json& require_field(const json& doc, const std::string& doc_path, const std::string& field);
const json& require_array(const json& doc, const std::string& doc_path, const std::string& field);

/// A value that cannot be read as the type asked for (see json_int). It is a
/// nlohmann::json::exception, so parse_fields reports it like nlohmann's own type errors.
class JsonValueError : public nlohmann::json::exception {
 public:
  explicit JsonValueError(const std::string& what) : nlohmann::json::exception(0, what.c_str()) {}
};

/// `j` as an int: an integer in int range, or a floating-point number with such an integral
/// value (3.0). Throws JsonValueError otherwise. Use instead of j.get<int>(), which converts
/// 1e300 or 4294967296 without a word (undefined behaviour for out-of-range floats).
int json_int(const json& j);
/// An array of such ints (instead of j.get<std::vector<int>>()).
std::vector<int> json_ints(const json& j);
/// obj.value(key, fallback) for an int field: `fallback` when obj has no `key`.
int json_int_value(const json& obj, const char* key, int fallback);

/// Runs `parse` (which reads fields of a document from `path`) and turns nlohmann's type and
/// range errors into InvalidInputError(path, "malformed content: ..."), so that a wrong field
/// type is reported like any other bad input (exit 3). Use around every *_from_json call.
template <typename F>
auto parse_fields(const std::string& path, F&& parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(path, std::string("malformed content: ") + e.what());
  }
}

}  // namespace xparam
