// fast_json_parse: where the fast path accepts a text it must build exactly nlohmann's DOM (same
// value types, same numbers, last of repeated keys); where nlohmann rejects a text the fast path
// must too (it never accepts what the canonical parser refuses). Checked on hand-picked edge
// cases and on seeded random mutations of a typical intermediate.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "common/fast_json_parse.h"

using namespace xparam;
using json = nlohmann::json;

namespace {

// nlohmann's dump() tells 1 from 1.0 and -0 from 0, so equal dumps mean equal DOMs.
std::string canonical(const json& j) { return j.dump(); }

// "ok": nlohmann parsed it; `dump` its DOM.
struct Reference {
  bool ok = false;
  std::string dump;
};
Reference reference(const std::string& text) {
  Reference r;
  try {
    r.dump = canonical(json::parse(text));
    r.ok = true;
  } catch (const json::exception&) {
  }
  return r;
}

const char* kTypical = R"J({
  "schema": "xparam.relaxed/1",
  "parts": [
    {"id": 3, "uv": [[0.125, -0.5], [1e-3, 2.5E+2]], "faces": [0, 17, 4294967296],
     "offset": -12, "ok": true, "none": null, "flag": false, "empty": [], "obj": {}},
    {"id": 4, "uv": [], "name": "leg (left)"}
  ],
  "provenance": {"tool": "xparam-relax", "version": "0.9", "parameters": {"w": 0.03}}
})J";

}  // namespace

TEST(FastJsonParse, TypicalDocumentTakesTheFastPathWithNlohmannsDom) {
  json fast;
  ASSERT_TRUE(try_parse_json_fast(kTypical, fast)) << "a plain intermediate must not fall back";
  EXPECT_EQ(canonical(fast), reference(kTypical).dump) << "fast DOM differs from nlohmann's";
  EXPECT_TRUE(fast["parts"][0]["faces"][2].is_number_unsigned()) << "non-negative integer type";
  EXPECT_TRUE(fast["parts"][0]["offset"].is_number_integer() &&
              !fast["parts"][0]["offset"].is_number_unsigned())
      << "negative integer type";
  EXPECT_TRUE(fast["parts"][0]["uv"][1][0].is_number_float()) << "1e-3 must be a double";
}

TEST(FastJsonParse, EdgeCasesAgreeWithNlohmannOrFallBack) {
  const std::vector<std::string> cases = {
      "{}",
      "[]",
      "0",
      "-0",
      "-0.0",
      "1.0",
      "1E2",
      "1e-2",
      "123456789012345678",
      "18446744073709551615",  // uint64 max: unsigned
      "18446744073709551616",  // one more: nlohmann makes it a double; fast path falls back
      "-9223372036854775808",  // int64 min
      "-9223372036854775809",
      "1e400",
      "-1e400",
      "1e-400",
      "4.9e-324",
      "2.2250738585072014e-308",
      "0.1",
      "3.141592653589793238462643383279",
      "[1,2,3]",
      "[1,]",
      "[,1]",
      "{\"a\":1,}",
      "{\"a\":1,\"a\":2}",  // repeated key: last value
      "{\"a\" 1}",
      "{a:1}",
      "[01]",
      "[1.]",
      "[.5]",
      "[+1]",
      "[1e]",
      "[1e+]",
      "[-]",
      "[--1]",
      "\"x\\ny\"",
      "\"\\u00e9\"",
      "\"\xc3\xa9\"",
      "\"tab\there\"",
      "\"unterminated",
      "tru",
      "nul",
      "[true,false,null]",
      "[1] x",
      "[1]   \n",
      "  {\"k\": [ ]  }  ",
      "\xef\xbb\xbf{}",
      "",
      " ",
      "[[[[[[[[[[1]]]]]]]]]]",
      "/* c */ {}",
      "{\"a\":[1,2],\"b\":{\"c\":\"d\"}}",
      "NaN",
      "[Infinity]",
      "[1,2",
      "{\"a\":",
      "\"\x7f\"",
      "\"\x1f\""};
  for (const std::string& text : cases) {
    json fast;
    const bool ok = try_parse_json_fast(text, fast);
    const Reference ref = reference(text);
    if (ok) {
      EXPECT_TRUE(ref.ok) << "fast path accepted what nlohmann rejects: " << text;
      EXPECT_EQ(canonical(fast), ref.dump) << "different DOM for: " << text;
    }
  }
  // The plain ones must take the fast path (otherwise it would be no faster).
  for (const char* text : {"-0", "18446744073709551615", "-9223372036854775808", "[1,2,3]",
                           "{\"a\":1,\"a\":2}", "[true,false,null]"}) {
    json fast;
    EXPECT_TRUE(try_parse_json_fast(text, fast)) << "plain text fell back: " << text;
  }
  json deep;
  const std::string nested = std::string(1000, '[') + std::string(1000, ']');
  EXPECT_FALSE(try_parse_json_fast(nested, deep)) << "deep nesting must go to nlohmann";
}

TEST(FastJsonParse, RandomMutationsNeverDisagreeWithNlohmann) {
  std::mt19937 rng(20261215);
  const std::string base = kTypical;
  const std::string alphabet = "{}[],:\"\\-+.eE0123456789 \ntrufalsn\x01\x80";
  int accepted = 0, rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t pos = rng() % text.size();
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 3) {
        case 0:
          text[pos] = c;
          break;
        case 1:
          text.insert(text.begin() + static_cast<long>(pos), c);
          break;
        default:
          text.erase(pos, 1 + rng() % 3);
          break;
      }
      if (text.empty()) text = "x";
    }
    json fast;
    const bool ok = try_parse_json_fast(text, fast);
    const Reference ref = reference(text);
    if (ok) {
      ++accepted;
      ASSERT_TRUE(ref.ok) << "trial " << trial << ": fast path accepted a text nlohmann rejects:\n"
                          << text;
      ASSERT_EQ(canonical(fast), ref.dump) << "trial " << trial << ": different DOM for\n" << text;
    } else if (!ref.ok) {
      ++rejected;
    }
  }
  EXPECT_GT(accepted, 100) << "too few mutations parsed: the test checks little";
  EXPECT_GT(rejected, 100) << "too few mutations broke the text: the test checks little";
}
