// Untrusted input at the command line (docs/security.md): names that would become code in the
// files demcal writes, exports whose manifest points outside their folder, two runs writing one
// output, and configs that would need more memory than the machine has. Each is refused at once
// with one line naming the file, key or output and what was expected.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "synthetic.hpp"

namespace {

using namespace demcal::cli_test;

std::size_t lines(const std::string& text) {
  std::size_t n = 0;
  for (const char c : text) n += c == '\n' ? 1 : 0;
  return n;
}

// The tiny programme with one custom test named `name` (a TOML basic string, escapes allowed).
std::string config_with_custom_test(const std::string& toml_name) {
  return tiny_config() + "\n[[custom]]\nname = \"" + toml_name +
         "\"\nstart = \"iso_nu0.700\"\ndirection = [1, 0, 0]\nrate_tc = 1e-3\nstrain = 0.01\n";
}

// Hostile names, each with what the refusal must say about it.
struct HostileName {
  std::string toml;  // as written in the TOML string
  std::string why;
};
const std::vector<HostileName>& hostile_names() {
  static const std::vector<HostileName> names = {
      {"x$(touch MARKER)", "contains the character '$'"},
      {"x`touch MARKER`", "contains the character '`'"},
      {"a'''b", "contains the character '''"},
      {"a,b", "contains the character ','"},
      {"a b", "contains the character ' '"},
      {"a\\nshell touch MARKER", "contains the byte \\x0a"},
      {"a\\\"b", "contains the character '\"'"},
      {"../x", "contains the character '/'"},
      {".hidden", "starts with '.'"},
      {std::string(65, 'a'), "is 65 characters long, more than 64"},
  };
  return names;
}

std::string with_marker(std::string s, const fs::path& marker) {
  for (std::size_t at; (at = s.find("MARKER")) != std::string::npos;)
    s.replace(at, 6, marker.string());
  return s;
}

TEST(UntrustedConfig, HostileTestNamesAreRefusedByEveryCommandThatReadsTheConfig) {
  // A name relative to the working directory the commands share with this test, so that the
  // names stay the same length whatever TMPDIR is (an absolute path could push a name past 64
  // characters, and the refusal would then give the length as its reason).
  const fs::path marker = fs::current_path() / "demcal_marker_config";
  fs::remove(marker);
  const fs::path exported = scratch("hostile_export");
  for (const HostileName& n : hostile_names()) {
    const std::string cfg =
        write_file("hostile.toml", config_with_custom_test(with_marker(n.toml, marker.filename())));
    for (const std::string& cmd :
         {"simulate " + cfg + " --dry-run", "export lammps " + cfg + " -o " + exported.string()}) {
      const Result r = run_demcal(cmd);
      EXPECT_EQ(r.code, 2) << cmd << "\n" << r.output;
      EXPECT_EQ(lines(r.errors), 1u) << cmd << "\n" << r.errors;
      EXPECT_NE(r.errors.find("hostile.toml:"), std::string::npos) << r.errors;
      EXPECT_NE(r.errors.find("custom[0].name"), std::string::npos) << r.errors;
      EXPECT_NE(r.errors.find(n.why), std::string::npos) << n.toml << ": " << r.errors;
    }
  }
  EXPECT_FALSE(fs::exists(marker));
  EXPECT_FALSE(fs::exists(exported / "run.sh"));
}

TEST(UntrustedConfig, UnusualButValidNamesAreAcceptedAndQuotedAsShellWords) {
  const std::string cfg = write_file("unusual.toml", config_with_custom_test("a+b-c.d_1"));
  const fs::path dir = scratch("unusual_export");
  const Result r = run_demcal("export lammps " + cfg + " -o " + dir.string() + " --overwrite");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string script = read_file(dir / "run.sh");
  EXPECT_NE(script.find("run_test 'a+b-c.d_1'"), std::string::npos) << script;
  EXPECT_TRUE(fs::exists(dir / "in.a+b-c.d_1.lammps"));
}

TEST(UntrustedConfig, ANameWhoseSnapshotNamesWouldBeTooLongIsRefusedBeforeRunning) {
  // 60 characters pass the rule, but the records would hold "<name>.checkpoint" (71).
  const std::string name(60, 'c');
  const std::string cfg = write_file("long_name.toml", config_with_custom_test(name));
  const Result r = run_demcal("simulate " + cfg + " --dry-run");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(lines(r.errors), 1u) << r.errors;
  EXPECT_NE(r.errors.find("long_name.toml: test '" + name + "' makes the snapshot '" + name +
                          ".checkpoint' is 71 characters long, more than 64"),
            std::string::npos)
      << r.errors;
}

// Replaces the first `from` in the file with `to`.
void replace_in_file(const fs::path& path, const std::string& from, const std::string& to) {
  std::string text = read_file(path);
  const std::size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from << " in " << path;
  text.replace(at, from.size(), to);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
}

TEST(UntrustedExport, ManifestNamesOutsideTheFolderOrNotNamesAreRefusedByImport) {
  const fs::path dir = scratch("manifest_export");
  const std::string cfg = write_file("manifest.toml", tiny_config());
  ASSERT_EQ(run_demcal("export lammps " + cfg + " -o " + dir.string() + " --overwrite").code, 0);
  const std::string manifest = read_file(dir / "manifest.toml");
  struct Case {
    std::string from, to, key, why;
  };
  const std::vector<Case> cases = {
      {"config = \"config.toml\"", "config = \"/etc/passwd\"", "config",
       "contains the character '/'"},
      {"dump = \"prepare.stage1.dump\"", "dump = \"../../etc/hostname\"", "test[0].stage[0].dump",
       "contains the character '/'"},
      {"input = \"in.prepare.lammps\"", "input = \"..\"", "test[0].input", "starts with '.'"},
      {"log = \"log.prepare.lammps\"", "log = \"log.$(x)\"", "test[0].log",
       "contains the character '$'"},
      {"name = \"prepare\"", "name = \"pre\\npare\"", "test[0].name", "contains the byte \\x0a"},
  };
  const fs::path out = scratch("manifest_import.h5");
  for (const Case& c : cases) {
    std::ofstream(dir / "manifest.toml", std::ios::binary | std::ios::trunc) << manifest;
    replace_in_file(dir / "manifest.toml", c.from, c.to);
    const Result r = run_demcal("import lammps " + dir.string() + " -o " + out.string());
    EXPECT_EQ(r.code, 2) << c.to << "\n" << r.output;
    EXPECT_EQ(lines(r.errors), 1u) << r.errors;
    EXPECT_NE(r.errors.find("manifest.toml: " + c.key + ": expected"), std::string::npos)
        << r.errors;
    EXPECT_NE(r.errors.find(c.why), std::string::npos) << r.errors;
    EXPECT_FALSE(fs::exists(out));
  }
}

// Holds the output lock of `output` the way a running demcal does (docs/security.md, "One
// writer per output"): flock on ".<name>.lock" beside it, the holder written into it.
class HeldLock {
 public:
  HeldLock(const fs::path& output, const std::string& holder)
      : path_(output.parent_path() / ("." + output.filename().string() + ".lock")) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    EXPECT_GE(fd_, 0);
    EXPECT_EQ(::flock(fd_, LOCK_EX | LOCK_NB), 0);
    EXPECT_EQ(::write(fd_, holder.data(), holder.size()), static_cast<ssize_t>(holder.size()));
  }
  ~HeldLock() { ::close(fd_); }
  HeldLock(const HeldLock&) = delete;
  HeldLock& operator=(const HeldLock&) = delete;
  [[nodiscard]] const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  int fd_ = -1;
};

TEST(OutputLock, ASecondWriterOfTheSameOutputIsRefusedAtOnceWithTheHoldersPid) {
  const std::string records = scratch("locked_records.h5").string();
  demcal::records::write_run(synthetic::make_run(1e-3, 1e-3, 3), records);
  const fs::path params = scratch("locked.toml");
  const fs::path run_dir = scratch("locked_run");
  const std::string cfg = write_file("locked_cfg.toml", tiny_config());
  const fs::path sim_out = scratch("locked_sim.h5");
  struct Case {
    fs::path output;
    std::string shown;  // the output as given on the command line
    std::string command;
  };
  const std::vector<Case> cases = {
      {params, params.string(), "fit " + records + " -o " + params.string() + " -q"},
      {sim_out, sim_out.string(), "simulate " + cfg + " -o " + sim_out.string()},
      {run_dir, run_dir.string() + "/", "run " + cfg + " -o " + run_dir.string() + "/"},
  };
  for (const Case& c : cases) {
    const HeldLock held(c.output, "pid 424242 on elsewhere\n");
    const Result r = run_demcal(c.command);
    EXPECT_EQ(r.code, 2) << c.command << "\n" << r.output;
    EXPECT_EQ(lines(r.errors), 1u) << r.errors;
    EXPECT_NE(r.errors.find(c.shown + " is being written by another demcal process "
                                      "(pid 424242 on elsewhere"),
              std::string::npos)
        << r.errors;
    EXPECT_FALSE(fs::exists(c.output)) << c.output;
  }
  // A lock file and a temporary output left by a killed run (no process holds the lock) are
  // taken over and removed, even when the command then fails on its input.
  const fs::path stale = params.parent_path() / ("." + params.filename().string() + ".lock");
  std::ofstream(stale) << "pid 1 on elsewhere\n";
  std::ofstream(params.string() + ".tmp") << "half a parameter file";
  const std::string not_records = write_file("not_records.h5", "not HDF5\n");
  Result r = run_demcal("fit " + not_records + " -o " + params.string() + " -q");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_FALSE(fs::exists(params.string() + ".tmp"));
  r = run_demcal("fit " + records + " -o " + params.string() + " -q");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(params));
}

TEST(MemoryEstimate, AConfigFarBeyondTheMachinesMemoryIsRefusedBeforeAnythingIsAllocated) {
  std::string text = tiny_config();
  text.replace(text.find("count = 250"), 11, "count = 100000000");
  const std::string cfg = write_file("huge.toml", text);
  const fs::path out = scratch("huge.h5");
  const Result r = run_demcal("simulate " + cfg + " -o " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(lines(r.errors), 1u) << r.errors;
  // At least one snapshot of 1e8 particles (ten doubles each) must be held: 8 GB or more.
  const std::string head = "huge.toml: the run needs about ";
  const std::size_t at = r.errors.find(head);
  ASSERT_NE(at, std::string::npos) << r.errors;
  std::istringstream figure(r.errors.substr(at + head.size()));
  double amount = 0.0;
  std::string unit;
  figure >> amount >> unit;
  EXPECT_TRUE(unit == "TB" || (unit == "GB" && amount >= 8.0)) << r.errors;
  EXPECT_NE(r.errors.find(" of memory (particles.count = 100000000: "), std::string::npos)
      << r.errors;
  EXPECT_NE(r.errors.find("B available; use fewer particles"), std::string::npos) << r.errors;
  EXPECT_FALSE(fs::exists(out));
  // The dry run states the estimate and runs nothing.
  const Result dry = run_demcal("simulate " + cfg + " --dry-run");
  EXPECT_EQ(dry.code, 0) << dry.output;
  EXPECT_NE(dry.output.find("memory about "), std::string::npos) << dry.output;
}

}  // namespace

namespace {

TEST(UntrustedToml, DeepNestingIsRefusedByEveryCommandWithOneLine) {
  // 50,000 segments once overflowed toml++'s stack (SIGSEGV) in every command that read the file.
  std::string deep_key;
  for (int i = 0; i < 50000; ++i) deep_key += "a.";
  deep_key += "a = 1\n";
  const std::string config = write_file("deep_config.toml", "[particles]\n" + deep_key);
  const std::string params =
      write_file("deep_params.toml", "[" + deep_key.substr(0, 99999) + "]\n");
  const std::string records = scratch("deep_records.h5").string();
  demcal::records::write_run(synthetic::make_run(1e-3, 1e-3, 3), records);
  const fs::path report_dir = scratch("deep_report");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simulate " + config + " --dry-run", "deep_config.toml:2: TOML nesting depth exceeds"},
      {"export lammps " + config + " -o " + scratch("deep_export").string(),
       "deep_config.toml:2: TOML nesting depth exceeds"},
      {"predict " + params + " --path iso -o " + scratch("deep.csv").string(),
       "deep_params.toml:1: TOML nesting depth exceeds"},
      {"report " + records + " " + params + " -o " + report_dir.string(),
       "deep_params.toml:1: TOML nesting depth exceeds"},
      {"fit " + records + " --initial " + params + " -o " + scratch("deep_fit.toml").string(),
       "deep_params.toml:1: TOML nesting depth exceeds"},
  };
  for (const auto& [command, message] : cases) {
    const Result r = run_demcal(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.output;
    EXPECT_EQ(lines(r.errors), 1u) << command << "\n" << r.errors;
    EXPECT_NE(r.errors.find(message), std::string::npos) << command << "\n" << r.errors;
  }
  EXPECT_FALSE(fs::exists(report_dir));
}

}  // namespace

namespace {

TEST(MaxMemory, EveryCommandThatReadsRecordsHoldsTheFileToTheBudget) {
  const std::string records = scratch("budget.h5").string();
  demcal::records::write_run(synthetic::make_run(1e-3, 1e-3, 3), records);
  const std::string params = scratch("budget_defaults.toml").string();
  ASSERT_EQ(run_demcal("predict --write-defaults " + params).code, 0);
  const std::vector<std::string> commands = {
      "fit " + records + " -o " + scratch("budget_fit.toml").string(),
      "report " + records + " " + params + " -o " + scratch("budget_report").string(),
      "pack " + records + " -o " + scratch("budget_pack.h5").string(),
  };
  for (const std::string& c : commands) {
    Result r = run_demcal(c + " --max-memory 2kB");
    EXPECT_EQ(r.code, 2) << c << "\n" << r.output;
    EXPECT_EQ(lines(r.errors), 1u) << r.errors;
    EXPECT_NE(r.errors.find("budget.h5: the datasets claim "), std::string::npos) << r.errors;
    EXPECT_NE(r.errors.find("more than the memory budget of 2.0 kB (--max-memory)"),
              std::string::npos)
        << r.errors;
    r = run_demcal(c + " --max-memory lots");
    EXPECT_EQ(r.code, 2) << c << "\n" << r.output;
    EXPECT_NE(r.errors.find("--max-memory: expected a size such as 8GB"), std::string::npos)
        << r.errors;
  }
  EXPECT_EQ(run_demcal(commands[0] + " --max-memory 1GiB -q").code, 0);
}

}  // namespace

namespace {

TEST(UntrustedConfig, RatesTooSlowForAnyRunAreRefused) {
  // 1e-300 once overflowed the stages' step counts (undefined behaviour; found by fuzzing).
  std::string text = config_with_custom_test("slow");
  text.replace(text.find("rate_tc = 1e-3\nstrain"), 14, "rate_tc = 1e-300");
  const std::string cfg = write_file("slow.toml", text);
  for (const std::string& cmd : {"simulate " + cfg + " --dry-run",
                                 "export lammps " + cfg + " -o " + scratch("slow").string()}) {
    const Result r = run_demcal(cmd);
    EXPECT_EQ(r.code, 2) << cmd << "\n" << r.output;
    EXPECT_NE(r.errors.find("slow.toml:"), std::string::npos) << r.errors;
    EXPECT_NE(r.errors.find("custom[0].rate_tc: value 1e-300 is below the slowest rate, 1e-12"),
              std::string::npos)
        << r.errors;
  }
}

}  // namespace

namespace {

TEST(UntrustedToml, ControlCharactersInKeysAndValuesStayOnOneLine) {
  // A quoted key or a string value may hold a line break or a terminal escape; the message that
  // quotes it shows them as \xNN (fuzz_config and fuzz_params found both).
  const std::string cfg = write_file("ctl_config.toml", "[particles]\n\"a\\nb\\u001b[2J\" = 1\n");
  const std::string params = write_file("ctl_params.toml", "[isotropic]\n\"a\\nb\" = 1\n");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simulate " + cfg + " --dry-run",
       "ctl_config.toml:2: particles.a\\x0ab\\x1b[2J: unknown key"},
      {"predict " + params + " --path iso -o " + scratch("ctl.csv").string(),
       "ctl_params.toml:2: isotropic.a\\x0ab: unknown key"},
  };
  for (const auto& [command, message] : cases) {
    const Result r = run_demcal(command);
    EXPECT_EQ(r.code, 2) << command << "\n" << r.output;
    EXPECT_EQ(lines(r.errors), 1u) << r.errors;
    EXPECT_NE(r.errors.find(message), std::string::npos) << r.errors;
  }
}

}  // namespace
