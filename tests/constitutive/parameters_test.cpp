// The parameter type: layout, validation messages, TOML round trip, errors on bad files, and the
// atomic write.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/constitutive/parameters.hpp"
#include "scratch_dir.hpp"

namespace dc = demcal::constitutive;

namespace {

// A complete, valid parameter file written by hand.
constexpr const char* kGoodFile = R"(
schema_version = 1

[isotropic]
C0 = { value = 6, fixed = true }
C1 = 8.164
alpha = { value = 0.57, lower = 0.1, upper = 2.0, std_error = 0.01 }
nu_c = 0.665
phi_c = 0.13
phi_v = 15.0
p0 = 0.039
gamma_p = 0.011

[anisotropy.beta_s]
form = "linear"
a = 20.0
b = -30.0

[anisotropy.s_max]
form = "power"
a = 0.3
b = -0.2
x0 = { value = 0.01, fixed = true }

[anisotropy.beta_F]
form = "constant"
a = 10.0

[anisotropy.F_max]
form = "constant"
a = 0.05

[metadata]
source = "hand-written test file"
)";

// kGoodFile with one line replaced (the first line that starts with `prefix`).
std::string with_line(const std::string& prefix, const std::string& replacement) {
  std::istringstream in(kGoodFile);
  std::string out, line;
  bool done = false;
  while (std::getline(in, line)) {
    if (!done && line.rfind(prefix, 0) == 0) {
      out += replacement + "\n";
      done = true;
    } else {
      out += line + "\n";
    }
  }
  EXPECT_TRUE(done) << prefix;
  return out;
}

// Expects from_toml to throw a ParameterError whose key is `key` and whose message contains each
// fragment.
void expect_error(const std::string& text, const std::string& key,
                  const std::vector<std::string>& fragments) {
  try {
    (void)dc::ModelParameters::from_toml(text, "test.toml");
    ADD_FAILURE() << "no error for key " << key;
  } catch (const dc::ParameterError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find("test.toml"), std::string::npos) << msg;
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << msg << " / " << f;
  }
}

}  // namespace

TEST(Parameters, LayoutAndNames) {
  dc::ModelParameters mp;
  const std::vector<std::string> expected = {"C0",       "C1",      "alpha",    "nu_c",
                                             "phi_c",    "phi_v",   "p0",       "gamma_p",
                                             "beta_s.a", "s_max.a", "beta_F.a", "F_max.a"};
  ASSERT_EQ(mp.size(), static_cast<int>(expected.size()));
  for (int i = 0; i < mp.size(); ++i) EXPECT_EQ(mp.parameters()[i].name, expected[i]);
  mp.set_form(dc::AnisotropyQuantity::kSMax, dc::FormKind::kPower, std::vector{0.3, -0.2, 0.01});
  EXPECT_EQ(mp.index("s_max.a"), 9);
  EXPECT_EQ(mp.index("s_max.b"), 10);
  EXPECT_EQ(mp.index("s_max.x0"), 11);
  EXPECT_TRUE(mp.at("s_max.x0").fixed);
  EXPECT_EQ(mp.index("beta_F.a"), 12);
  EXPECT_EQ(mp.index("nonexistent"), -1);
  EXPECT_THROW((void)mp.at("nonexistent"), std::out_of_range);
  const auto m = mp.coefficients();
  EXPECT_EQ(m.aniso.s_max.kind, dc::FormKind::kPower);
  EXPECT_EQ(m.aniso.s_max.c[1], -0.2);
  EXPECT_EQ(m.aniso.beta_F.c[0], 10.0);
  EXPECT_EQ(m.iso.nu_c, 0.665);
  EXPECT_THROW(mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kLinear, std::vector{1.0}),
               std::invalid_argument);
}

TEST(Parameters, IsValidNamesTheOffendingParameter) {
  struct Case {
    const char* name;
    double value;
    const char* fragment;
  };
  const std::vector<Case> cases = {{"C0", 0.0, "> 0"},
                                   {"C1", -1.0, ">= 0"},
                                   {"alpha", 0.0, "> 0"},
                                   {"alpha", -0.5, "> 0"},
                                   {"nu_c", 1.2, "(0, 1)"},
                                   {"nu_c", 0.0, "(0, 1)"},
                                   {"phi_c", 1.5, "[0, 1]"},
                                   {"phi_v", -2.0, ">= 0"},
                                   {"p0", -0.1, "> 0"},
                                   {"gamma_p", 5.0, "1/ln(1/nu_c)"},
                                   {"beta_s.a", 0.0, "> 0"},
                                   {"s_max.a", -0.1, ">= 0"},
                                   {"C1", std::nan(""), "finite"}};
  for (const Case& c : cases) {
    dc::ModelParameters mp;
    mp.set_value(c.name, c.value);
    std::string error;
    EXPECT_FALSE(mp.is_valid(&error)) << c.name;
    EXPECT_NE(error.find(std::string("'") + c.name + "'"), std::string::npos) << error;
    EXPECT_NE(error.find(c.fragment), std::string::npos) << error;
    EXPECT_FALSE(mp.is_valid(nullptr));
  }
}

TEST(Parameters, IsValidChecksFormsAndBounds) {
  dc::ModelParameters mp;
  std::string error;
  // A linear rate that turns negative before nu = 1 (x_max = 1/0.665 - 1 = 0.5038).
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kLinear, std::vector{10.0, -30.0});
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("'beta_s.b'"), std::string::npos) << error;
  // A power law with negative exponent and no offset is infinite at jamming.
  mp = dc::ModelParameters();
  mp.set_form(dc::AnisotropyQuantity::kSMax, dc::FormKind::kPower, std::vector{0.3, -0.2, 0.0});
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("'s_max.b'"), std::string::npos) << error;
  mp.set_value("s_max.x0", 0.01);
  EXPECT_TRUE(mp.is_valid(&error)) << error;
  // An exponential keeps the sign of a at every nu: any b, but a >= 0 (a > 0 for a rate).
  mp = dc::ModelParameters();
  mp.set_form(dc::AnisotropyQuantity::kFMax, dc::FormKind::kExponential, std::vector{0.04, -9.0});
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kExponential, std::vector{80.0, -4.5});
  EXPECT_TRUE(mp.is_valid(&error)) << error;
  mp.set_value("F_max.a", -0.01);
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("'F_max.a'"), std::string::npos) << error;
  mp.set_value("F_max.a", 0.04);
  mp.set_value("beta_s.a", 0.0);
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("'beta_s.a'"), std::string::npos) << error;
  // Bounds.
  mp.at("alpha").lower = 0.6;
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("'alpha'"), std::string::npos);
  EXPECT_NE(error.find("lower bound"), std::string::npos);
  mp.at("alpha").lower = 0.1;
  mp.at("alpha").upper = 0.05;
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("exceeds upper bound"), std::string::npos) << error;
  mp.at("alpha").upper.reset();
  mp.at("alpha").std_error = -1.0;
  EXPECT_FALSE(mp.is_valid(&error));
  EXPECT_NE(error.find("std_error"), std::string::npos) << error;
}

TEST(Parameters, ReadsHandWrittenFile) {
  const auto mp = dc::ModelParameters::from_toml(kGoodFile, "good.toml");
  EXPECT_EQ(mp.value("C0"), 6.0);
  EXPECT_TRUE(mp.at("C0").fixed);
  EXPECT_FALSE(mp.at("C1").fixed);
  EXPECT_EQ(mp.at("alpha").lower, 0.1);
  EXPECT_EQ(mp.at("alpha").upper, 2.0);
  EXPECT_EQ(mp.at("alpha").std_error, 0.01);
  EXPECT_EQ(mp.form(dc::AnisotropyQuantity::kBetaS), dc::FormKind::kLinear);
  EXPECT_EQ(mp.value("beta_s.b"), -30.0);
  EXPECT_EQ(mp.form(dc::AnisotropyQuantity::kSMax), dc::FormKind::kPower);
  EXPECT_TRUE(mp.at("s_max.x0").fixed);
  EXPECT_EQ(mp.value("s_max.x0"), 0.01);
  EXPECT_EQ(mp.metadata().at("source"), "hand-written test file");
}

TEST(Parameters, TomlRoundTripIsExact) {
  auto mp = dc::ModelParameters::from_toml(kGoodFile);
  mp.set_value("C1", 8.164000000000001);  // a value needing 16 significant digits
  mp.set_value("p0", 1.0 / 3.0);
  mp.at("p0").std_error = 1e-300;
  mp.metadata()["quote\"and\\slash"] = "line\nbreak\ttab";
  const std::string text = mp.to_toml();
  const auto back = dc::ModelParameters::from_toml(text, "round-trip");
  EXPECT_EQ(back, mp) << text;
  EXPECT_EQ(back.to_toml(), text);
  // Defaults too, and an exponential form.
  const dc::ModelParameters d;
  EXPECT_EQ(dc::ModelParameters::from_toml(d.to_toml()), d);
  dc::ModelParameters e;
  e.set_form(dc::AnisotropyQuantity::kFMax, dc::FormKind::kExponential, std::vector{0.04, -9.0});
  const std::string et = e.to_toml();
  EXPECT_NE(et.find("form = \"exponential\""), std::string::npos) << et;
  EXPECT_EQ(dc::ModelParameters::from_toml(et), e);
}

TEST(Parameters, FileRoundTripIsAtomic) {
  const demcal::test_support::ScratchDir scratch("demcal_constitutive_test");
  const auto path = scratch / "params.toml";
  const auto mp = dc::ModelParameters::from_toml(kGoodFile);
  dc::write_parameter_file(mp, path);
  EXPECT_FALSE(std::filesystem::exists(path.string() + ".tmp"));
  EXPECT_EQ(dc::read_parameter_file(path), mp);
  try {
    (void)dc::read_parameter_file(scratch / "missing.toml");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const dc::ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.toml"), std::string::npos);
  }
}

std::string read_whole(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream os;
  os << f.rdbuf();
  return os.str();
}

// A write that fails half-way (the file size limit, as a full disk would) in a child process with
// SIGXFSZ ignored, so that write() returns EFBIG: one line naming PATH.tmp and the system's
// reason, no PATH.tmp left, the old file untouched.
TEST(Parameters, FailedWriteLeavesNoTemporaryFileAndTheOldFile) {
  const demcal::test_support::ScratchDir dir("demcal_constitutive_write_test");
  const auto path = dir / "params.toml";
  const std::string tmp = path.string() + ".tmp";
  std::ofstream(path, std::ios::binary) << "old content\n";

  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(fds[0]);
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{100, 100};  // bytes per file: the first write stops at 100
    std::string msg = "no error";
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) {
      msg = "setrlimit failed";
    } else {
      try {
        dc::write_text_file_atomically(path, std::string(100000, 'x'));
      } catch (const std::runtime_error& e) {
        msg = e.what();
      }
    }
    const ssize_t n = ::write(fds[1], msg.data(), msg.size());
    ::_exit(n == static_cast<ssize_t>(msg.size()) ? 0 : 1);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) {
    msg.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  EXPECT_EQ(msg, tmp + ": cannot write: " + std::strerror(EFBIG));
  EXPECT_FALSE(std::filesystem::exists(tmp));
  EXPECT_EQ(read_whole(path), "old content\n");
}

// The other ways a write fails: no folder to write in, a folder under the final name, a symbolic
// link planted at PATH.tmp (refused, not followed: its target keeps its content).
TEST(Parameters, OtherFailedWritesNameTheFileAndTheReason) {
  const demcal::test_support::ScratchDir dir("demcal_constitutive_write_test2");
  const auto expect = [](const std::filesystem::path& p, const std::string& message) {
    try {
      dc::write_text_file_atomically(p, "new\n");
      ADD_FAILURE() << "no error for " << p;
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), message);
    }
  };
  const auto missing = dir / "missing" / "params.toml";
  expect(missing, missing.string() + ".tmp: cannot open for writing: " + std::strerror(ENOENT));

  const auto folder = dir / "folder";
  std::filesystem::create_directories(folder / "inside");
  expect(folder, folder.string() + ": cannot rename " + folder.string() +
                     ".tmp to it: " + std::strerror(EISDIR));
  EXPECT_FALSE(std::filesystem::exists(folder.string() + ".tmp"));
  EXPECT_TRUE(std::filesystem::is_directory(folder / "inside"));

  const auto linked = dir / "linked.toml";
  const auto target = dir / "target";
  std::ofstream(target, std::ios::binary) << "target\n";
  std::filesystem::create_symlink(target, linked.string() + ".tmp");
  expect(linked, linked.string() + ".tmp: cannot open for writing: " + std::strerror(ELOOP));
  EXPECT_EQ(read_whole(target), "target\n");
  EXPECT_FALSE(std::filesystem::exists(linked));
}

TEST(Parameters, BadFilesNameTheKey) {
  expect_error(with_line("alpha", ""), "isotropic.alpha", {"missing"});
  expect_error(with_line("alpha", "alpha = \"fast\""), "isotropic.alpha",
               {"got \"fast\"", "expected a number"});
  expect_error(with_line("nu_c", "nu_c = 1.2"), "isotropic.nu_c", {"(0, 1)"});
  expect_error(with_line("alpha", "alpha = 0.0"), "isotropic.alpha", {"> 0"});
  expect_error(with_line("alpha", "alpha = -1"), "isotropic.alpha", {"> 0"});
  expect_error(with_line("C1", "C1 = { fixed = true }"), "isotropic.C1.value", {"missing"});
  expect_error(with_line("C1", "C1 = { value = 8.0, fixd = true }"), "isotropic.C1.fixd",
               {"unknown key", "fixed"});
  expect_error(with_line("C1", "C1 = { value = 8.0, fixed = 1 }"), "isotropic.C1.fixed",
               {"got 1", "true or false"});
  expect_error(with_line("C1", "C2 = 8.0"), "isotropic.C2", {"unknown key"});
  // A near miss gets the nearest key, anything else the keys of the table.
  expect_error(with_line("alpha", "alpah = 0.57"), "isotropic.alpah",
               {"unknown key; did you mean 'isotropic.alpha'?"});
  expect_error(with_line("alpha", "volume = 0.57"), "isotropic.volume",
               {"unknown key; expected one of: C0, C1, alpha, gamma_p, nu_c, p0, phi_c, phi_v"});
  expect_error(
      with_line("form = \"linear\"", "form = \"cubic\""), "anisotropy.beta_s.form",
      {"\"cubic\" is not allowed", "\"constant\", \"linear\", \"power\", \"exponential\""});
  expect_error(with_line("form = \"linear\"", "form = 3"), "anisotropy.beta_s.form",
               {"expected a string"});
  expect_error(with_line("form = \"linear\"", ""), "anisotropy.beta_s.form", {"missing"});
  expect_error(with_line("b = -30.0", ""), "anisotropy.beta_s.b", {"missing"});
  expect_error(with_line("form = \"linear\"", "form = \"constant\""), "anisotropy.beta_s.b",
               {"unknown key"});
  expect_error(with_line("b = -30.0", "b = -300.0"), "anisotropy.beta_s.b", {">= 0", "nu = 1"});
  expect_error(with_line("schema_version", "schema_version = 2"), "schema_version", {"expected 1"});
  expect_error(with_line("schema_version", "schema = 1"), "schema", {"unknown key"});
  expect_error(with_line("[anisotropy.F_max]", "[anisotropy.G_max]"), "anisotropy.G_max",
               {"unknown key"});
  expect_error(with_line("source", "source = 3"), "metadata.source", {"expected a string"});
  expect_error("[isotropic]\nC0 = 6\n", "isotropic.C1", {"missing"});
  expect_error("schema_version = 1\n", "isotropic", {"missing", "table"});
  expect_error("isotropic = 3\n", "isotropic", {"expected a table"});
  expect_error(with_line("p0", "p0 = "), "", {"test.toml:11:", "TOML syntax error"});
}

// kGoodFile has no [jamming] table, as every file written before the jamming branches: it reads
// with no branch values. Branches (any printable name, dots included) round-trip exactly.
TEST(Parameters, JammingBranchesAreOptionalAndRoundTrip) {
  const auto old = dc::ModelParameters::from_toml(kGoodFile, "old.toml");
  EXPECT_TRUE(old.branch_nu_c().empty());
  EXPECT_EQ(old.to_toml().find("[jamming"), std::string::npos);

  auto mp = old;
  dc::Parameter b;
  b.value = 0.6641;
  b.lower = 0.5;
  b.upper = 0.6685;
  b.std_error = 1.4e-4;
  mp.set_branch_nu_c("decompression", b);
  b.value = 0.6605;
  b.std_error.reset();
  mp.set_branch_nu_c("uni.compression", b);
  mp.set_branch_nu_c("d2 \"#[x]", b);
  b.value = 0.6587;
  mp.set_branch_nu_c("decompression", b);  // replaces
  // In the byte order of their names, after every other parameter.
  const auto branches = mp.branch_nu_c();
  ASSERT_EQ(branches.size(), 3U);
  EXPECT_EQ(branches[0]->name, "nu_c.d2 \"#[x]");
  EXPECT_EQ(branches[1]->name, "nu_c.decompression");
  EXPECT_EQ(branches[1]->value, 0.6587);
  EXPECT_EQ(mp.parameters().back().name, "nu_c.uni.compression");
  const std::string text = mp.to_toml();
  EXPECT_NE(text.find("\n\"decompression\" = { value = 0.6587, lower = 0.5, upper = 0.6685 }\n"),
            std::string::npos)
      << text;
  const auto back = dc::ModelParameters::from_toml(text, "branches.toml");
  EXPECT_EQ(back, mp) << text;
  EXPECT_EQ(back.to_toml(), text);
  // The model part before the branches is unchanged: the laws see the same coefficients.
  EXPECT_EQ(back.coefficients().iso.nu_c, old.coefficients().iso.nu_c);
  mp.clear_branch_nu_c();
  EXPECT_EQ(mp, old);
  EXPECT_THROW(mp.set_branch_nu_c("", b), std::invalid_argument);
  EXPECT_THROW(mp.set_branch_nu_c("line\nbreak", b), std::invalid_argument);
}

// The whole line: the file, the line, the key, what was found and what is expected. An absent
// key points at its table: [isotropic] is line 4 of kGoodFile (line 1 is empty).
TEST(Parameters, KeyErrorsNameTheFileAndTheKey) {
  try {
    (void)dc::ModelParameters::from_toml(with_line("alpha", ""), "test.toml");
    ADD_FAILURE() << "no error";
  } catch (const dc::ParameterError& e) {
    EXPECT_STREQ(e.what(),
                 "test.toml:4: isotropic.alpha: missing, expected a number or a table "
                 "{value = ...}");
  }
}

// Each refusal starts "FILE:LINE: KEY: " with the line of the value in kGoodFile (counted by
// hand: C1 6, alpha 7, nu_c 8, the form of s_max 20, its x0 23) and shows the value given.
TEST(Parameters, KeyErrorsNameTheLineOfTheValue) {
  struct Case {
    std::string text;
    std::string prefix;
    std::string value;
  };
  const std::vector<Case> cases = {
      {with_line("nu_c", "nu_c = 1.2"), "test.toml:8: isotropic.nu_c: ", "1.2"},
      {with_line("alpha", "alpha = \"fast\""), "test.toml:7: isotropic.alpha: ", "\"fast\""},
      {with_line("alpha", "alpha = 0.0"), "test.toml:7: isotropic.alpha: ", "0.0"},
      {with_line("C1", "C2 = 8.0"), "test.toml:6: isotropic.C2: ", "unknown key"},
      {with_line("form = \"power\"", "form = \"cubic\""),
       "test.toml:20: anisotropy.s_max.form: ", "\"cubic\""},
      {with_line("x0", "x0 = { value = 0.01, fixed = 2 }"),
       "test.toml:23: anisotropy.s_max.x0.fixed: ", "2"},
  };
  for (const Case& c : cases) {
    try {
      (void)dc::ModelParameters::from_toml(c.text, "test.toml");
      ADD_FAILURE() << "no error for " << c.prefix;
    } catch (const dc::ParameterError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(c.prefix, 0), 0u) << msg;
      EXPECT_NE(msg.find(c.value, c.prefix.size()), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
}

TEST(Parameters, BadJammingBranchesNameTheKey) {
  const auto with = [](const std::string& table) {
    return with_line("[metadata]", table + "\n[metadata]");
  };
  expect_error(with("[jamming.branches]\ncompression = 1.5"), "jamming.branches.compression",
               {"(0, 1)"});
  expect_error(with("[jamming.branches]\ncompression = \"high\""), "jamming.branches.compression",
               {"expected a number"});
  expect_error(with("[jamming.branches]\ncompression = { valu = 0.66 }"),
               "jamming.branches.compression.valu", {"unknown key"});
  expect_error(with("[jamming]\nbranch = 3"), "jamming.branch", {"unknown key"});
  expect_error("jamming = 3\n" + std::string(kGoodFile), "jamming", {"expected a table"});
  expect_error(with("[jamming]\nbranches = 3"), "jamming.branches", {"expected a table"});
  expect_error(with("[jamming.branches]\n\"\" = 0.66"), "jamming.branches", {"printable"});
}

// The evolving law of nu_c: its parameters after the anisotropy coefficients and before the
// branches, in the file under [jamming] with law = "evolving"; files without it (kGoodFile) have
// the constant law, whose coefficients leave nu_c where it is.
TEST(Parameters, JammingLawLayoutRoundTripAndOldFiles) {
  const auto old = dc::ModelParameters::from_toml(kGoodFile, "old.toml");
  EXPECT_EQ(old.jamming_law(), dc::JammingLaw::kConstant);
  const auto c = old.coefficients().jamming;
  EXPECT_EQ(c.nu_c0, 0.665);
  EXPECT_EQ(c.nu_c_compression, 0.665);
  EXPECT_EQ(c.beta_v, 0.0);
  EXPECT_EQ(dc::jamming_step(0.661, -0.01, 0.02, 0.7, c), 0.661);

  auto mp = old;
  dc::Parameter b;
  b.value = 0.664;
  mp.set_branch_nu_c("decompression", b);
  const std::vector<double> law = {0.6608, 0.6656, 8.4, 11.4, 0.6616, 0.0083, 19.5};
  mp.set_jamming_law(dc::JammingLaw::kEvolving, law);
  const auto names = dc::jamming_parameter_names();
  ASSERT_EQ(names.size(), law.size());
  const int first = mp.index("jamming.nu_c_compression");
  EXPECT_EQ(first, mp.index("F_max.a") + 1);
  for (std::size_t k = 0; k < names.size(); ++k) {
    EXPECT_EQ(mp.parameters()[first + k].name, "jamming." + std::string(names[k]));
  }
  EXPECT_EQ(mp.parameters().back().name, "nu_c.decompression");
  const auto e = mp.coefficients().jamming;
  EXPECT_EQ(e.nu_c_decompression, 0.6656);
  EXPECT_EQ(e.k_shear, 19.5);
  // A form set afterwards goes before the law and leaves it whole.
  mp.set_form(dc::AnisotropyQuantity::kFMax, dc::FormKind::kExponential, std::vector{0.04, -9.0});
  EXPECT_EQ(mp.coefficients().jamming.nu_c_shear, 0.6616);
  mp.at("jamming.beta_v").std_error = 1.1;
  const std::string text = mp.to_toml();
  EXPECT_NE(text.find("[jamming]\nlaw = \"evolving\"\nnu_c_compression = 0.6608\n"),
            std::string::npos)
      << text;
  const auto back = dc::ModelParameters::from_toml(text, "law.toml");
  EXPECT_EQ(back, mp) << text;
  EXPECT_EQ(back.to_toml(), text);
  mp.set_jamming_law(dc::JammingLaw::kConstant);
  EXPECT_EQ(mp.index("jamming.beta_v"), -1);
  EXPECT_EQ(mp.coefficients().jamming.beta_d, 0.0);
  EXPECT_THROW(mp.set_jamming_law(dc::JammingLaw::kEvolving, std::vector{1.0}),
               std::invalid_argument);
  // law = "constant" written by hand is the same as no law.
  EXPECT_EQ(dc::ModelParameters::from_toml(
                with_line("[metadata]", "[jamming]\nlaw = \"constant\"\n[metadata]")),
            old);
}

TEST(Parameters, BadJammingLawsNameTheKey) {
  const std::string law =
      "[jamming]\nlaw = \"evolving\"\nnu_c_compression = 0.661\nnu_c_decompression = 0.665\n"
      "beta_v = 8.0\nbeta_d = 11.0\nnu_c_shear = 0.6615\ndelta_shear = 0.008\nk_shear = 20.0\n";
  const auto with = [&law](const std::string& from, const std::string& to) {
    std::string t = law;
    t.replace(t.find(from), from.size(), to);
    return with_line("[metadata]", t + "[metadata]");
  };
  EXPECT_NO_THROW((void)dc::ModelParameters::from_toml(with("law", "law"), "ok.toml"));
  expect_error(with("\"evolving\"", "\"fast\""), "jamming.law", {"constant", "evolving", "fast"});
  expect_error(with("\"evolving\"", "3"), "jamming.law", {"got 3", "expected a string"});
  // The first unknown key in the order toml++ lists them.
  expect_error(with("\"evolving\"", "\"constant\""), "jamming.beta_d", {"unknown key"});
  expect_error(with("k_shear = 20.0\n", ""), "jamming.k_shear", {"missing"});
  expect_error(with("beta_v = 8.0", "beta_v = -1.0"), "jamming.beta_v", {">= 0"});
  expect_error(with("nu_c_shear = 0.6615", "nu_c_shear = 1.2"), "jamming.nu_c_shear", {"(0, 1)"});
  expect_error(with("delta_shear = 0.008", "delta_shear = 0.9"), "jamming.delta_shear",
               {"(0, 1)", "at jamming"});
  expect_error(with("k_shear = 20.0", "k_shear = 20.0\nk = 1"), "jamming.k", {"unknown key"});
}

std::string repeat(std::string_view s, std::size_t n) {
  std::string out;
  for (std::size_t i = 0; i < n; ++i) {
    out += s;
  }
  return out;
}

// 1-based number of the first line of kGoodFile that starts with `prefix`.
std::size_t line_of(const std::string& prefix) {
  std::istringstream in(kGoodFile);
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.rfind(prefix, 0) == 0) {
      return n;
    }
  }
  ADD_FAILURE() << prefix;
  return 0;
}

// The text that crashed toml++ (a 50,000-level dotted key or header), a line over 64 KiB and a
// file over 8 MiB: a one-line ParameterError "FILE:LINE: ..." naming the limit, for the whole
// document (key ""), before toml++ parses anything.
TEST(Parameters, TextsBeyondTheTomlLimitsAreRefusedInOneLine) {
  const std::string deep = repeat(".a", 49999);
  const auto expect = [](const std::string& text, const std::string& start) {
    try {
      (void)dc::ModelParameters::from_toml(text, "test.toml");
      ADD_FAILURE() << "no error, expected " << start;
    } catch (const dc::ParameterError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(start, 0), 0u) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      EXPECT_EQ(e.key(), "");
    }
  };
  const std::string depth = ": TOML nesting depth exceeds the limit of 32";
  expect(with_line("p0", "p0" + deep + " = 1"),
         "test.toml:" + std::to_string(line_of("p0")) + depth);
  expect(with_line("[metadata]", "[metadata" + deep + "]"),
         "test.toml:" + std::to_string(line_of("[metadata]")) + depth);
  expect(with_line("[anisotropy.F_max]", "[[anisotropy.F_max" + deep + "]]"),
         "test.toml:" + std::to_string(line_of("[anisotropy.F_max]")) + depth);
  expect(with_line("a = 0.05", "a = " + repeat("[", 50000) + repeat("]", 50000)),
         "test.toml:" + std::to_string(line_of("a = 0.05")) + depth);
  expect(with_line("source", "source = \"" + repeat("x", 70000) + "\""),
         "test.toml:" + std::to_string(line_of("source")) +
             ": line of 70011 bytes exceeds the limit of 65536 bytes");

  // Through read_parameter_file: the path names the file; a file over the size limit is refused
  // after reading no more than the limit.
  const demcal::test_support::ScratchDir dir("demcal_constitutive_limits_test");
  const auto path = dir / "deep_params.toml";
  std::ofstream(path, std::ios::binary) << "# line 1\n\nx" << deep << " = 1\n" << kGoodFile;
  try {
    (void)dc::read_parameter_file(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const dc::ParameterError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ":3" + depth, 0), 0u) << e.what();
  }
  const auto big = dir / "big_params.toml";
  std::ofstream(big, std::ios::binary) << kGoodFile << repeat("# padding\n", 900000);
  try {
    (void)dc::read_parameter_file(big);
    ADD_FAILURE() << "no error for " << big;
  } catch (const dc::ParameterError& e) {
    EXPECT_EQ(std::string(e.what()),
              "parameter file '" + big.string() +
                  "' is larger than the limit of 8388608 bytes of TOML text");
  }
}

// Dots, brackets and quotes inside strings and quoted keys do not count towards the depth.
TEST(Parameters, StringsFullOfDotsAndBracketsAreNotNesting) {
  const std::string noise = repeat("a.[b].{c}.", 500);
  const std::string text = with_line(
      "source", "source = '" + noise + "'\n\"" + noise + "\" = \"\"\"" + noise + "\"\"\"");
  const auto mp = dc::ModelParameters::from_toml(text, "test.toml");
  EXPECT_EQ(mp.metadata().at("source"), noise);
  EXPECT_EQ(mp.metadata().at(noise), noise);
}

// Metadata keys and values holding the quotes of every TOML string form, line breaks, control
// characters, DEL, backslashes, a forged table and Unicode read back as the same bytes, with no
// other key; the file is printable ASCII. Invalid UTF-8 reads back as U+0080..U+00FF.
TEST(Parameters, HostileMetadataReadsBackWithNothingAdded) {
  const std::vector<std::string> hostile = {"'''",
                                            "\"\"\"",
                                            "a'''\n[evil]\nx = '''",
                                            "\"\n[evil]\nx = \"",
                                            "\r\n\t\b\f",
                                            "\x01\x1f\x7f",
                                            std::string("nul\0", 4),
                                            "\\\"\\",
                                            "[isotropic]",
                                            "# comment",
                                            "\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80\xe2\x80\xae"};
  dc::ModelParameters mp;
  for (std::size_t i = 0; i < hostile.size(); ++i) {
    mp.metadata()[hostile[i]] = hostile[hostile.size() - 1 - i];
  }
  const std::string text = mp.to_toml();
  for (const char c : text) {
    ASSERT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7f)) << static_cast<int>(c) << "\n" << text;
  }
  const auto back = dc::ModelParameters::from_toml(text, "hostile.toml");
  EXPECT_EQ(back.metadata(), mp.metadata()) << text;
  EXPECT_EQ(back, mp);

  dc::ModelParameters bad;
  bad.metadata()["\xff"] = "\xc0\x80'''\n[evil]";
  const auto latin1 = dc::ModelParameters::from_toml(bad.to_toml(), "bad.toml").metadata();
  ASSERT_EQ(latin1.size(), 1u);
  EXPECT_EQ(latin1.begin()->first, "\xc3\xbf");
  EXPECT_EQ(latin1.begin()->second, "\xc3\x80\xc2\x80'''\n[evil]");
}

TEST(Parameters, ShippedPaperFileIsTheDefaults) {
  const auto mp =
      dc::read_parameter_file(std::filesystem::path(DEMCAL_CONSTITUTIVE_DATA_DIR) / "paper.toml");
  EXPECT_EQ(mp, dc::ModelParameters());
}
