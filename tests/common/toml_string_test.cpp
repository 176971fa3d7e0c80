// toml_basic_string(): hostile strings (quotes of every TOML string form, line breaks, control
// characters, DEL, backslashes, a forged table, Unicode) written as a value and as a key read back
// through toml++ as the same bytes, with no other key; the output is printable ASCII; invalid
// UTF-8 becomes U+0080..U+00FF, byte by byte.
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demcal/common/toml_string.hpp"

namespace {

using demcal::common::toml_basic_string;

std::vector<std::string> hostile_strings() {
  std::vector<std::string> v = {
      "'''",
      "\"\"\"",
      "a'''\n[evil]\nx = 1\n'''",
      "a\"\"\"\n[evil]\nx = 1\n\"\"\"",
      "\"\n[evil]\nkey = \"v",
      "\n",
      "\r",
      "\r\n",
      "\t",
      "\x01",
      "\x7f",
      "\x1b[31mred",
      std::string("nul\0byte", 8),
      "\\",
      "\\\"",
      "C:\\path\\u0041",
      "[evil]",
      "[[evil]]",
      "# not a comment",
      "a.b.c",
      "= 1",
      "",
      " ",
      "\xc3\xa9t\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80",  // été € and an emoji (4 bytes)
      "\xe2\x80\xa8\xe2\x80\xae",                         // U+2028 line separator, U+202E RLO
      "\xef\xbb\xbf",                                     // a byte-order mark
  };
  std::string all_ascii;
  for (int c = 0; c < 128; ++c) all_ascii += static_cast<char>(c);
  v.push_back(all_ascii);
  return v;
}

TEST(TomlBasicString, HostileStringsReadBackAsValuesAndKeys) {
  for (const std::string& s : hostile_strings()) {
    const std::string q = toml_basic_string(s);
    for (const char c : q) {
      ASSERT_TRUE(c >= 0x20 && c < 0x7f) << "not printable ASCII: " << q;
    }
    const std::string text = "value = " + q + "\n" + q + " = 1\n[t]\nafter = true\n";
    toml::table doc;
    ASSERT_NO_THROW(doc = toml::parse(text)) << text;
    EXPECT_EQ(doc["value"].value_or(std::string("?")), s) << q;
    // The key of the second line is s itself: unless s is "value" there are three keys.
    EXPECT_EQ(doc.size(), 3u) << text;
    ASSERT_NE(doc.get(s), nullptr) << q;
    EXPECT_EQ(doc.get(s)->value_or(0), 1) << q;
    EXPECT_TRUE(doc["t"]["after"].value_or(false)) << q;
    EXPECT_EQ(doc["t"].as_table()->size(), 1u) << q;
  }
}

TEST(TomlBasicString, Escapes) {
  EXPECT_EQ(toml_basic_string("plain"), "\"plain\"");
  EXPECT_EQ(toml_basic_string("a\"b\\c"), R"("a\"b\\c")");
  EXPECT_EQ(toml_basic_string("\b\t\n\f\r"), R"("\b\t\n\f\r")");
  EXPECT_EQ(toml_basic_string(std::string("\0\x01\x1f\x7f", 4)), R"("\u0000\u0001\u001F\u007F")");
  EXPECT_EQ(toml_basic_string("\xc3\xa9"), R"("\u00E9")");
  EXPECT_EQ(toml_basic_string("\xe2\x82\xac"), R"("\u20AC")");
  EXPECT_EQ(toml_basic_string("\xf0\x9f\x98\x80"), R"("\U0001F600")");
  EXPECT_EQ(toml_basic_string("'''"), R"("'''")");
}

// Bytes that are not UTF-8 cannot be a TOML string: each becomes the code point of its value.
TEST(TomlBasicString, InvalidUtf8BecomesLatin1CodePoints) {
  EXPECT_EQ(toml_basic_string("\xff"), R"("\u00FF")");
  EXPECT_EQ(toml_basic_string("a\x80z"), R"("a\u0080z")");
  EXPECT_EQ(toml_basic_string("\xc0\x80"), R"("\u00C0\u0080")");            // overlong NUL
  EXPECT_EQ(toml_basic_string("\xed\xa0\x80"), R"("\u00ED\u00A0\u0080")");  // a surrogate
  EXPECT_EQ(toml_basic_string("\xf4\x90\x80\x80"), R"("\u00F4\u0090\u0080\u0080")");  // > U+10FFFF
  EXPECT_EQ(toml_basic_string("\xe2\x82"), R"("\u00E2\u0082")");                      // truncated
  EXPECT_EQ(toml_basic_string("\xe2\x82z"), R"("\u00E2\u0082z")");  // cut by ASCII
  const toml::table doc = toml::parse("k = " + toml_basic_string("\xff\xfe") + "\n");
  EXPECT_EQ(doc["k"].value_or(std::string()), "\xc3\xbf\xc3\xbe");
}

}  // namespace
