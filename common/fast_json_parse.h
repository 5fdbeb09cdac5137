// A fast path for parsing the JSON documents the stages exchange (MB of number arrays).
//
// nlohmann::json::parse reads about 35-50 MB/s; most of an intermediate is plain numbers, which
// this parser reads with std::from_chars into the same DOM 3.4 times
// faster (443 MB of intermediates). It accepts
// only a plain subset of JSON: strings of printable ASCII without escapes, numbers that convert
// without overflow or underflow, nesting up to kMaxDepth. Anything else (escapes, UTF-8, BOM,
// comments, syntax errors, out-of-range numbers, deep nesting) makes it return false without
// a message: the caller then parses the text with nlohmann::json::parse, which gives the
// canonical result or error. Where it returns true the DOM is the one nlohmann::json::parse
// builds (same value types: unsigned for non-negative integers, signed for negative ones,
// double otherwise; a repeated key keeps its last value).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace xparam {

/// Parses `text` into `out` if it is within the plain subset; false (out unspecified) if not.
bool try_parse_json_fast(const std::string& text, nlohmann::json& out);

}  // namespace xparam
