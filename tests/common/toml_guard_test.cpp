// check_toml_text(): the texts that crash toml++ (50,000-level dotted keys and headers) refused
// quickly with one line naming the source, line and limit; deep arrays and inline tables; strings
// and comments full of dots and brackets accepted, and the string forms that could make the lexer
// lose its place; the line and size limits; every TOML file the project ships accepted; and the
// count never below the depth of the document toml++ builds.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demcal/common/toml_guard.hpp"

namespace {

namespace fs = std::filesystem;
using demcal::common::check_toml_text;
using demcal::common::TomlLimitError;
using demcal::common::TomlLimits;

std::string repeat(std::string_view s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

// "" when the guard accepts the text, else its message.
std::string refusal(std::string_view text, const TomlLimits& limits = {}) {
  try {
    check_toml_text(text, "deep.toml", limits);
  } catch (const TomlLimitError& e) {
    return e.what();
  }
  return "";
}

// The 50,000-level texts of the crash report: refused on their line in well under a second (the
// scan is linear and stops at the 33rd level), with one line naming the file, the line and 32.
void expect_refused_quickly(const std::string& text, std::size_t line) {
  const auto t0 = std::chrono::steady_clock::now();
  try {
    check_toml_text(text, "deep.toml");
    ADD_FAILURE() << "accepted: " << text.substr(0, 60);
  } catch (const TomlLimitError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("deep.toml:" + std::to_string(line) + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find("nesting depth exceeds the limit of 32"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_EQ(e.line(), line);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
}

TEST(TomlGuard, RefusesTheFiftyThousandLevelDottedKey) {
  expect_refused_quickly("a" + repeat(".a", 49999) + " = 1\n", 1);
  expect_refused_quickly(
      "x = 1\n# a comment\ny = \"\"\"\n.\n\"\"\"\n" + ("a" + repeat(".a", 49999)) + " = 1\n", 6);
  // Quoted segments count like bare ones, and whitespace around the dots changes nothing.
  expect_refused_quickly("\"a\"" + repeat(" . 'b'", 49999) + " = 1\n", 1);
  // With no '=' (a syntax error, but counted as it is read).
  expect_refused_quickly("a" + repeat(".a", 49999), 1);
  // Inside an inline table, after a first key.
  expect_refused_quickly("t = { x = 1, " + ("a" + repeat(".a", 49999)) + " = 1 }\n", 1);
}

TEST(TomlGuard, RefusesTheFiftyThousandLevelHeaders) {
  expect_refused_quickly("[a" + repeat(".a", 49999) + "]\n", 1);
  expect_refused_quickly("[[a" + repeat(".a", 49999) + "]]\n", 1);
  expect_refused_quickly("x = 1\n\n[a" + repeat(".a", 49999) + "]\nb = 2\n", 3);
  // An unclosed header is a syntax error, but counts all the same.
  expect_refused_quickly("[a" + repeat(".a", 49999), 1);
}

TEST(TomlGuard, RefusesDeepArraysAndInlineTables) {
  expect_refused_quickly("x = " + repeat("[", 50000) + repeat("]", 50000) + "\n", 1);
  expect_refused_quickly("x = " + repeat("{a = ", 50000) + "1" + repeat("}", 50000) + "\n", 1);
  // Arrays over several lines, with comments between the brackets: line 32 opens the 32nd [.
  expect_refused_quickly("x = [\n" + repeat("[ # [\n", 40) + "]\n", 32);
}

// The figures themselves: `x = ` + n brackets puts the innermost values at depth 1 + n.
TEST(TomlGuard, DepthLimitIsExact) {
  EXPECT_EQ(refusal("x = " + repeat("[", 31) + repeat("]", 31)), "");
  EXPECT_NE(refusal("x = " + repeat("[", 32) + repeat("]", 32)), "");
  EXPECT_EQ(refusal("x = " + repeat("{ a = ", 15) + "1" + repeat(" }", 15)), "");  // 1 + 2 * 15
  EXPECT_NE(refusal("x = " + repeat("{ a = ", 16) + "1" + repeat(" }", 16)), "");
  EXPECT_EQ(refusal("a" + repeat(".a", 31) + " = 1"), "");
  EXPECT_NE(refusal("a" + repeat(".a", 32) + " = 1"), "");
  EXPECT_EQ(refusal("[a" + repeat(".a", 31) + "]"), "");
  EXPECT_NE(refusal("[a" + repeat(".a", 32) + "]"), "");
  // Header, key and brackets add up: 10 + 10 + 12 = 32, one more is 33.
  const std::string header = "[h" + repeat(".h", 9) + "]\n";
  const std::string key = "k" + repeat(".k", 9);
  EXPECT_EQ(refusal(header + key + " = " + repeat("[", 12) + repeat("]", 12)), "");
  EXPECT_NE(refusal(header + key + " = " + repeat("[", 13) + repeat("]", 13)), "");
  EXPECT_NE(refusal(header + key + ".k = " + repeat("[", 12) + repeat("]", 12)), "");
  // A later, shallower header starts again from its own depth.
  EXPECT_EQ(refusal(header + key + " = 1\n[t]\n" + key + " = " + repeat("[", 21) + repeat("]", 21)),
            "");
  // Another limit.
  TomlLimits two;
  two.max_depth = 2;
  EXPECT_EQ(refusal("a.b = 1\nc = [1, 2]\n[t]\nd = 1\n", two), "");
  EXPECT_NE(refusal("a.b.c = 1\n", two), "");
  EXPECT_NE(refusal("[t]\nd = [1]\n", two), "");
  EXPECT_NE(refusal("[a.b.c]\n", two), "");
}

// Dots, brackets, braces, '=', '#' and quotes inside strings and comments do not count.
TEST(TomlGuard, AcceptsStringsAndCommentsFullOfDotsAndBrackets) {
  const std::string noise = repeat(".[{=#", 2000);
  const std::vector<std::string> texts = {
      "x = \"" + noise + "\"\n",
      "x = '" + noise + "'\n",
      "x = \"\"\"\n" + noise + "\n" + noise + "\n\"\"\"\n",
      "x = '''\n" + noise + "\n" + noise + "\n'''\n",
      "\"" + noise + "\" = 1\n",                       // a quoted key
      "'" + noise + "'.b = 1\n",                       // a quoted segment
      "[\"" + noise + "\".'" + noise + "']\nx = 1\n",  // quoted header segments
      "# " + noise + "\nx = 1 # " + noise + "\n",
      "x = [\"" + noise + "\", '" + noise + "'] # " + noise + "\n",
      "x = { a = \"" + noise + "\", b = '" + noise + "' }\n",
      // Escapes in basic strings: \" and \\ do not end them.
      "x = \"a\\\"" + noise + "\\\\\"\ny = 1\n",
      "x = \"\"\"a\\\"\"\"" + noise + "\"\"\"\n",  // \""" does not close a multi-line string
      // A line-ending backslash in a multi-line basic string.
      "x = \"\"\"a \\\n  " + noise + "\\\n\"\"\"\n",
      // Up to two quotes before the closing three belong to the string.
      "x = \"\"\"a\"\"\"\"\"\ny = '''b'''''\nz = \"\"\"\"\"\"\n",
      "x = \"\"\ny = ''\nz = \"\"\"\"\"\"\nw = ''''''\n",  // empty strings of each form
      // Dotted values are not keys.
      "x = 1.5\ny = [1.5, 2.5e3, 1979-05-27T07:32:00.999Z]\n",
  };
  for (const auto& text : texts) {
    EXPECT_EQ(refusal(text), "") << text.substr(0, 80);
    EXPECT_NO_THROW(static_cast<void>(toml::parse(text))) << text.substr(0, 80);
  }
}

// Each string form ends where TOML ends it: a lexer that ended it elsewhere would take the deep key
// after it for string content (or the string after it for a key) and miss it.
TEST(TomlGuard, FindsTheDeepKeyRightAfterEachStringForm) {
  const std::string deep = "a" + repeat(".a", 40) + " = 1";
  const std::vector<std::string> before = {
      "\"a\\\"\"",          // "a\"": an escaped quote does not end it
      "\"a\\\\\"",          // "a\\": an escaped backslash does not escape the quote
      "'a\\'",              // 'a\': a backslash is no escape in a literal string
      "\"\"\"a\"\"\"\"\"",  // """a""""": content a"", then the closing three
      "'''a'''''",          // the same for literal strings
      "\"\"\"a\"\"\"\"",    // """a"""": content a", then the closing three
      "'''a''''",           // the same for literal strings
      "\"\"",
      "''",
      "\"\"\"\"\"\"",
      "''''''",  // empty strings
      "\"\"\"a\nb\"\"\"",
      "'''a\nb'''",  // over two lines
  };
  for (const auto& s : before) {
    const std::string text = "t = { x = " + s + ", " + deep + " }\n";
    const std::string msg = refusal(text);
    EXPECT_NE(msg.find("nesting depth"), std::string::npos) << text.substr(0, 60);
    // And toml++ itself reads these strings so (it would build the deep key): the same text with
    // a shallow key parses.
    EXPECT_NO_THROW(static_cast<void>(toml::parse("t = { x = " + s + ", a.a = 1 }\n"))) << s;
  }
}

// Where toml++ stops at a syntax error the guard need not agree, but it must not lose its place
// for what follows: an unclosed single-line string ends with its line.
TEST(TomlGuard, UnclosedStringsEndWithTheirLine) {
  const std::string deep = "a" + repeat(".a", 40) + " = 1\n";
  EXPECT_NE(refusal("x = \"abc\n" + deep).find("deep.toml:2: "), std::string::npos);
  EXPECT_NE(refusal("x = 'abc\n" + deep).find("deep.toml:2: "), std::string::npos);
  EXPECT_NE(refusal("\"abc\n" + deep).find("deep.toml:2: "), std::string::npos);
}

TEST(TomlGuard, LineLengthLimit) {
  const std::size_t max = TomlLimits{}.max_line_bytes;
  const std::string ok = "x = \"" + repeat("a", max - 6) + "\"";  // max bytes exactly
  ASSERT_EQ(ok.size(), max);
  EXPECT_EQ(refusal("y = 1\n" + ok + "\nz = 2\n"), "");
  EXPECT_EQ(refusal(ok), "");  // the last line, without a line break
  const std::string msg = refusal("y = 1\n" + ok + "a\nz = 2\n");
  EXPECT_EQ(msg, "deep.toml:2: line of 65537 bytes exceeds the limit of 65536 bytes");
  // Inside a multi-line string and a comment too.
  EXPECT_EQ(refusal("x = '''\n\n" + repeat("b", max + 1) + "\n'''\n"),
            "deep.toml:3: line of 65537 bytes exceeds the limit of 65536 bytes");
  EXPECT_NE(refusal("# " + repeat("c", max)), "");
}

TEST(TomlGuard, SizeLimit) {
  TomlLimits small;
  small.max_bytes = 100;
  const std::string text = repeat("x = 1\n", 16);  // 96 bytes
  EXPECT_EQ(refusal(text, small), "");
  EXPECT_EQ(refusal(text + "y = 2\n", small),
            "deep.toml:17: TOML text of 102 bytes exceeds the limit of 100 bytes");
  const std::string big(TomlLimits{}.max_bytes + 1, '\n');
  EXPECT_EQ(refusal(big),
            "deep.toml:8388609: TOML text of 8388609 bytes exceeds the limit of "
            "8388608 bytes");
}

// A source name is untrusted too (a path from the command line): the message stays one line.
TEST(TomlGuard, MessageIsOneLineWhateverTheSource) {
  try {
    check_toml_text("a" + repeat(".a", 100) + " = 1", "evil\n[x]\x1b.toml");
    FAIL() << "accepted";
  } catch (const TomlLimitError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("evil\\x0a[x]\\x1b.toml:1: ", 0), 0u) << e.what();
    EXPECT_EQ(e.detail().rfind("TOML nesting depth exceeds the limit of 32", 0), 0u);
  }
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Every TOML file of the repository: the examples, the shipped data (the paper's parameter file
// written by demcal fit), the test data and the fuzz corpus. They reach depth 7 (the correlation
// matrices of [[calibration.anisotropy.forms_tried]]), far below the limit.
TEST(TomlGuard, AcceptsEveryShippedFile) {
  const fs::path root = DEMCAL_SOURCE_DIR;
  int files = 0;
  for (const char* dir :
       {"examples", "data", "tests/data", "tests/constitutive/data", "tests/fuzz/corpus/config"}) {
    for (const auto& entry : fs::directory_iterator(root / dir)) {
      if (entry.path().extension() != ".toml") continue;
      ++files;
      const std::string text = read_file(entry.path());
      EXPECT_EQ(refusal(text), "") << entry.path();
      TomlLimits seven;
      seven.max_depth = 7;
      EXPECT_EQ(refusal(text, seven), "") << entry.path();
    }
  }
  EXPECT_GE(files, 10);
  TomlLimits six;
  six.max_depth = 6;
  EXPECT_NE(refusal(read_file(root / "data/paper-parameters.toml"), six), "");
}

// Containers from the root to the deepest node of a parsed document.
std::size_t dom_depth(const toml::node& n) {
  std::size_t d = 0;
  if (const toml::table* t = n.as_table()) {
    for (const auto& [k, v] : *t) d = std::max(d, dom_depth(v));
    return d + 1;
  }
  if (const toml::array* a = n.as_array()) {
    for (const auto& v : *a) d = std::max(d, dom_depth(v));
    return d + 1;
  }
  return 0;
}

// The smallest max_depth the guard accepts for a text.
std::size_t guard_depth(const std::string& text) {
  std::size_t limit = 1;
  for (; limit < 64; ++limit) {
    TomlLimits l;
    l.max_depth = limit;
    if (refusal(text, l).empty()) break;
  }
  return limit;
}

// The guard's count bounds what toml++ builds: the parsed document (its root table not counted) is
// no deeper, or at most twice as deep where headers pass through arrays of tables.
TEST(TomlGuard, CountBoundsTheParsedDepth) {
  const std::vector<std::pair<std::string, std::size_t>> texts = {
      {"a.b.c = 1", 3},
      {"[a.b]\nc.d = [[1], [{ e.f = [2] }]]", 10},
      {"x = { \"a.b\" = { 'c.d' = [\"[[\", '{{'] } }\ny.z = \"\"\"\n[q.r.s]\n\"\"\"", 6},
      {"t = [\n  # ]]]\n  [ 1, 2 ], # {\n  [ [ 3 ] ],\n]\n", 4},
      {"[[a.b]]\nx = 1\n[[a.b]]\n[a.b.c]\nd = { e = { f = [[[]]] } }", 11},
      {"[[a]]\n[[a.b]]\n[[a.b.c]]\n[[a.b.c.d]]\nx = [1]", 6},
  };
  for (const auto& [text, count] : texts) {
    EXPECT_EQ(guard_depth(text), count) << text;
    const std::size_t built = dom_depth(toml::parse(text)) - 1;
    const bool arrays_of_tables = text.find("[[a") != std::string::npos;
    EXPECT_LE(built, arrays_of_tables ? 2 * count : count) << text;
  }
}

}  // namespace
