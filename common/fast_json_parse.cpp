#include "common/fast_json_parse.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <system_error>

namespace xparam {
namespace {

using json = nlohmann::json;

/// Deeper documents go to nlohmann's parser, which does not recurse.
constexpr int kMaxDepth = 256;

class Parser {
 public:
  explicit Parser(const std::string& text) : p_(text.data()), end_(text.data() + text.size()) {}

  bool document(json& out) {
    skip_ws();
    if (!value(out, 0)) return false;
    skip_ws();
    return p_ == end_;
  }

 private:
  void skip_ws() {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\n' || *p_ == '\r' || *p_ == '\t')) ++p_;
  }

  bool literal(const char* word, size_t n) {
    if (static_cast<size_t>(end_ - p_) < n) return false;
    for (size_t i = 0; i < n; ++i)
      if (p_[i] != word[i]) return false;
    p_ += n;
    return true;
  }

  // A string of printable ASCII without escapes; `p_` is on the opening quote.
  bool string(std::string& out) {
    const char* s = ++p_;
    while (p_ < end_) {
      const unsigned char c = static_cast<unsigned char>(*p_);
      if (c == '"') {
        out.assign(s, static_cast<size_t>(p_ - s));
        ++p_;
        return true;
      }
      if (c == '\\' || c < 0x20 || c >= 0x7f) return false;
      ++p_;
    }
    return false;
  }

  static bool digit(char c) { return c >= '0' && c <= '9'; }

  // The JSON number grammar -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?, with nlohmann's
  // value types. Integers that overflow 64 bits and doubles out of range are left to nlohmann.
  bool number(json& out) {
    const char* s = p_;
    const bool negative = *p_ == '-';
    if (negative) ++p_;
    if (p_ >= end_ || !digit(*p_)) return false;
    if (*p_ == '0') {
      ++p_;
    } else {
      while (p_ < end_ && digit(*p_)) ++p_;
    }
    bool is_float = false;
    if (p_ < end_ && *p_ == '.') {
      ++p_;
      if (p_ >= end_ || !digit(*p_)) return false;
      while (p_ < end_ && digit(*p_)) ++p_;
      is_float = true;
    }
    if (p_ < end_ && (*p_ == 'e' || *p_ == 'E')) {
      ++p_;
      if (p_ < end_ && (*p_ == '+' || *p_ == '-')) ++p_;
      if (p_ >= end_ || !digit(*p_)) return false;
      while (p_ < end_ && digit(*p_)) ++p_;
      is_float = true;
    }
    if (!is_float) {
      const char* d = negative ? s + 1 : s;
      std::uint64_t u = 0;
      for (const char* q = d; q < p_; ++q) {
        const std::uint64_t digit_value = static_cast<std::uint64_t>(*q - '0');
        if (u > (std::numeric_limits<std::uint64_t>::max() - digit_value) / 10) return false;
        u = 10 * u + digit_value;
      }
      if (!negative) {
        out = json(static_cast<json::number_unsigned_t>(u));
        return true;
      }
      constexpr std::uint64_t kMinMagnitude =
          static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()) + 1;
      if (u > kMinMagnitude) return false;
      const std::int64_t v = u == kMinMagnitude ? std::numeric_limits<std::int64_t>::min()
                                                : -static_cast<std::int64_t>(u);
      out = json(static_cast<json::number_integer_t>(v));
      return true;
    }
    double v = 0;
    const std::from_chars_result r = std::from_chars(s, p_, v);
    if (r.ec != std::errc() || r.ptr != p_ || !std::isfinite(v)) return false;
    out = json(static_cast<json::number_float_t>(v));
    return true;
  }

  bool value(json& out, int depth) {
    if (p_ >= end_) return false;
    switch (*p_) {
      case '{': {
        if (depth >= kMaxDepth) return false;
        ++p_;
        out = json::object();
        json::object_t& obj = out.get_ref<json::object_t&>();
        skip_ws();
        if (p_ < end_ && *p_ == '}') {
          ++p_;
          return true;
        }
        std::string key;
        while (true) {
          skip_ws();
          if (p_ >= end_ || *p_ != '"' || !string(key)) return false;
          skip_ws();
          if (p_ >= end_ || *p_ != ':') return false;
          ++p_;
          skip_ws();
          json v;
          if (!value(v, depth + 1)) return false;
          obj[key] = std::move(v);  // a repeated key keeps its last value, as in nlohmann
          skip_ws();
          if (p_ >= end_) return false;
          if (*p_ == ',') {
            ++p_;
            continue;
          }
          if (*p_ == '}') {
            ++p_;
            return true;
          }
          return false;
        }
      }
      case '[': {
        if (depth >= kMaxDepth) return false;
        ++p_;
        out = json::array();
        json::array_t& arr = out.get_ref<json::array_t&>();
        skip_ws();
        if (p_ < end_ && *p_ == ']') {
          ++p_;
          return true;
        }
        while (true) {
          skip_ws();
          arr.emplace_back();
          if (!value(arr.back(), depth + 1)) return false;
          skip_ws();
          if (p_ >= end_) return false;
          if (*p_ == ',') {
            ++p_;
            continue;
          }
          if (*p_ == ']') {
            ++p_;
            return true;
          }
          return false;
        }
      }
      case '"': {
        std::string s;
        if (!string(s)) return false;
        out = json(std::move(s));
        return true;
      }
      case 't':
        if (!literal("true", 4)) return false;
        out = json(true);
        return true;
      case 'f':
        if (!literal("false", 5)) return false;
        out = json(false);
        return true;
      case 'n':
        if (!literal("null", 4)) return false;
        out = json(nullptr);
        return true;
      default:
        if (*p_ == '-' || digit(*p_)) return number(out);
        return false;
    }
  }

  const char* p_;
  const char* end_;
};

}  // namespace

bool try_parse_json_fast(const std::string& text, nlohmann::json& out) {
  return Parser(text).document(out);
}

}  // namespace xparam
