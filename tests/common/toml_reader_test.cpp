// The shared strict TOML reading layer: every error is one line "FILE:LINE: KEY: DETAIL" with the
// line of the value (of the table when the key is absent), typed and range-checked reads, unknown
// keys refused with the nearest key or the list of keys, the module's own exception through the
// raise hook, and the text and file checks before toml++ parses.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/common/toml_guard.hpp"
#include "demcal/common/toml_reader.hpp"
#include "scratch_dir.hpp"

namespace dc = demcal::common;

namespace {

// The error `f` throws, as the layer composed it.
template <typename F>
dc::TomlError error_of(F&& f) {
  try {
    f();
  } catch (const dc::TomlError& e) {
    return e;
  }
  ADD_FAILURE() << "no error";
  return dc::TomlError("", 0, "", "");
}

constexpr const char* kText = R"(# line 1
count = 12
ratio = 0.5
flag = true
mode = "fast"
list = [1.0, 2.5]
ids = [3, 4]

[box]
side = 2

[[stage]]
rate = 1.0

[[stage]]
rate = -1.0
)";

}  // namespace

TEST(TomlReader, TypedReadsGiveTheValuesAndTheFallbacks) {
  const toml::table doc = dc::parse_toml(kText, "t.toml");
  dc::TableReader r(&doc, "", "t.toml");
  EXPECT_EQ(r.integer("count", 0, 1, 100), 12);
  EXPECT_EQ(r.number("ratio", 0.0, 0.0, 1.0), 0.5);
  EXPECT_EQ(r.number("count", 0.0, 0.0, 100.0), 12.0);  // an integer is a number
  EXPECT_TRUE(r.boolean("flag", false));
  EXPECT_EQ(r.string("mode", "", {"fast", "slow"}), "fast");
  EXPECT_EQ(r.numbers("list", {}, 0.0, 10.0), (std::vector<double>{1.0, 2.5}));
  EXPECT_EQ(r.integers("ids", 0, 10), (std::vector<std::int64_t>{3, 4}));
  EXPECT_EQ(r.number("absent", 7.5, 0.0, 10.0), 7.5);
  EXPECT_EQ(r.string("absent_too", "x"), "x");
  EXPECT_FALSE(r.optional_positive("nothing").has_value());
  dc::TableReader box = r.table("box");
  EXPECT_TRUE(box.present());
  EXPECT_EQ(box.number("side", 0.0, 0.0, 10.0), 2.0);
  box.finish();
  const auto stages = r.tables("stage");
  ASSERT_EQ(stages.size(), 2u);
  EXPECT_EQ(stages[0].path("rate"), "stage[0].rate");
  EXPECT_FALSE(r.table("missing").present());
  EXPECT_NO_THROW(r.finish());  // every key was read
}

TEST(TomlReader, ErrorsNameTheFileTheLineTheKeyAndWhatIsAllowed) {
  const toml::table doc = dc::parse_toml(kText, "t.toml");
  auto msg = [&doc](auto read) {
    dc::TableReader r(&doc, "", "t.toml");
    return std::string(error_of([&] { read(r); }).what());
  };
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.integer("count", 0, 1, 10); }),
            "t.toml:2: count: value 12 is out of range, expected an integer in [1, 10]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.integer("ratio", 0, 1, 10); }),
            "t.toml:3: ratio: got 0.5, expected an integer in [1, 10]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.number("mode", 0, 0, 1); }),
            "t.toml:5: mode: got \"fast\", expected a number in [0, 1]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.positive("box", 1.0); }),
            "t.toml:9: box: got a table, expected a finite number > 0");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.boolean("count", false); }),
            "t.toml:2: count: got 12, expected true or false");
  EXPECT_EQ(msg([](dc::TableReader& r) {
              (void)r.string("mode", "", {"slow", "exact"});
            }),
            "t.toml:5: mode: value \"fast\" is not allowed, expected one of \"slow\", \"exact\"");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.numbers("list", {}, 0.0, 2.0); }),
            "t.toml:6: list: entry 2.5 is not allowed, expected numbers in [0, 2]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.table("count"); }),
            "t.toml:2: count: got 12, expected a table [count]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.tables("box"); }),
            "t.toml:9: box: expected an array of tables [[box]]");
  // Subtables: the dotted path; elements of an array of tables: their index.
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.table("box").integer("side", 0, 5, 9); }),
            "t.toml:10: box.side: value 2 is out of range, expected an integer in [5, 9]");
  EXPECT_EQ(msg([](dc::TableReader& r) { (void)r.tables("stage")[1].positive("rate", 1.0); }),
            "t.toml:16: stage[1].rate: value -1.0 is out of range, expected a finite number > 0");
  // A key that must be there is located at its table.
  EXPECT_EQ(msg([](dc::TableReader& r) { r.table("box").require("depth", "a number"); }),
            "t.toml:9: box.depth: missing, expected a number");
}

TEST(TomlReader, UnknownKeysAreRefusedWithTheNearestKeyOrTheList) {
  const toml::table doc = dc::parse_toml("[box]\nsied = 1\n\n[other]\nzzz = 2\n", "u.toml");
  dc::TableReader r(&doc, "", "u.toml");
  dc::TableReader box = r.table("box");
  (void)box.number("side", 1.0, 0.0, 10.0);
  (void)box.number("depth", 1.0, 0.0, 10.0);
  EXPECT_STREQ(error_of([&] { box.finish(); }).what(),
               "u.toml:2: box.sied: unknown key; did you mean 'box.side'?");
  dc::TableReader other = r.table("other");
  other.accept({"alpha", "beta"});
  EXPECT_STREQ(error_of([&] { other.finish(); }).what(),
               "u.toml:5: other.zzz: unknown key; expected one of: alpha, beta");
  // Every key listed by keys() counts as read.
  dc::TableReader again(&doc, "", "u.toml");
  EXPECT_EQ(again.keys(), (std::vector<std::string>{"box", "other"}));
  EXPECT_NO_THROW(again.finish());
}

TEST(TomlReader, AnyNumberIsTakenWhereTheCallerChecksTheRange) {
  const toml::table doc = dc::parse_toml("a = nan\nb = -inf\nc = 9007199254740993\nd = 'x'\n", "n");
  dc::TableReader r(&doc, "", "n");
  EXPECT_TRUE(std::isnan(*r.optional_number("a")));
  EXPECT_EQ(*r.optional_number("b"), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(*r.optional_number("c"), 9007199254740992.0);  // 2^53 + 1: the nearest double
  EXPECT_FALSE(r.optional_number("e").has_value());
  EXPECT_STREQ(error_of([&] { (void)r.optional_number("d"); }).what(),
               "n:4: d: got \"x\", expected a number");
  // The range-checked read refuses what is not finite.
  EXPECT_STREQ(error_of([&] { (void)r.number("b", 0.0, -1e300, 1e300); }).what(),
               "n:2: b: value -inf is out of range, expected a number in [-1e+300, 1e+300]");
}

namespace {
struct ModuleError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
[[noreturn]] void raise_module_error(const dc::TomlError& e) {
  throw ModuleError("module: " + e.key() + " | " + e.detail());
}
}  // namespace

TEST(TomlReader, TheRaiseHookThrowsTheModulesOwnErrorDownToSubtables) {
  const toml::table doc = dc::parse_toml("[a]\n[a.b]\nx = 'y'\n", "h.toml");
  dc::TableReader r(&doc, "", "h.toml", {}, &raise_module_error);
  dc::TableReader b = r.table("a").table("b");
  try {
    (void)b.boolean("x", false);
    ADD_FAILURE() << "no error";
  } catch (const ModuleError& e) {
    EXPECT_STREQ(e.what(), "module: a.b.x | got \"y\", expected true or false");
  }
  EXPECT_THROW(dc::parse_toml("x = [", "h.toml", &raise_module_error), ModuleError);
  // Without a hook, the TomlError itself, with its parts.
  dc::TableReader plain(&doc, "", "h.toml");
  const dc::TomlError e = error_of([&] { (void)plain.table("a").table("b").boolean("x", false); });
  EXPECT_EQ(e.source(), "h.toml");
  EXPECT_EQ(e.line(), 3u);
  EXPECT_EQ(e.key(), "a.b.x");
  EXPECT_EQ(e.detail(), "got \"y\", expected true or false");
}

TEST(TomlReader, ParseErrorsAndLimitsNameTheLine) {
  const dc::TomlError syntax = error_of([] { (void)dc::parse_toml("a = 1\nb = \n", "s.toml"); });
  EXPECT_EQ(syntax.line(), 2u);
  EXPECT_GT(syntax.column(), 0u);
  EXPECT_EQ(std::string(syntax.what())
                .rfind("s.toml:2:" + std::to_string(syntax.column()) + ": TOML syntax error: ", 0),
            0u)
      << syntax.what();
  std::string deep = "# 1\nk";
  for (int i = 0; i < 40; ++i) deep += ".k";
  deep += " = 1\n";
  EXPECT_STREQ(error_of([&] { (void)dc::parse_toml(deep, "d.toml"); }).what(),
               "d.toml:2: TOML nesting depth exceeds the limit of 32 (each segment of a dotted "
               "key or [table] header and each open [ or { counts one)");
  // Control characters of a key stay on one line.
  const toml::table doc = dc::parse_toml("\"a\\nb\" = 1\n", "c.toml");
  dc::TableReader r(&doc, "", "c.toml");
  EXPECT_STREQ(error_of([&] { r.finish(); }).what(), "c.toml:1: a\\x0ab: unknown key");
}

TEST(TomlReader, FilesAreReadUpToTheSizeLimit) {
  const demcal::test_support::ScratchDir scratch("demcal_toml_reader_test");
  const std::filesystem::path& dir = scratch.path();
  const auto missing = (dir / "missing.toml").string();
  EXPECT_STREQ(error_of([&] { (void)dc::read_text_file(missing, "config file"); }).what(),
               ("cannot open config file '" + missing + "'").c_str());
  const auto small = dir / "small.toml";
  std::ofstream(small, std::ios::binary) << "x = 1\n";
  EXPECT_EQ(dc::read_text_file(small.string(), "config file"), "x = 1\n");
  const auto big = dir / "big.toml";
  {
    std::ofstream out(big, std::ios::binary);
    const std::string line(1023, '#');
    for (std::size_t i = 0; i <= dc::TomlLimits{}.max_bytes / 1024; ++i) out << line << '\n';
  }
  EXPECT_STREQ(error_of([&] { (void)dc::read_text_file(big.string(), "parameter file"); }).what(),
               ("parameter file '" + big.string() +
                "' is larger than the limit of 8388608 bytes of TOML text")
                   .c_str());
}

TEST(TomlReader, SuggestionsAreNearMissesOnly) {
  EXPECT_EQ(dc::edit_distance("kitten", "sitting"), 3u);  // the textbook example
  EXPECT_EQ(dc::edit_distance("", "abc"), 3u);
  EXPECT_EQ(dc::nearest_key("nu_maxx", {"nu_min", "nu_max", "rate"}), "nu_max");
  EXPECT_EQ(dc::nearest_key("completely_else", {"nu_min", "nu_max"}), "");
}
