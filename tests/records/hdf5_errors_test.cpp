// What the reader refuses and how it says so; what the writer refuses without harming an
// existing file; files written the way another code (h5py) would write them.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>

#include "demcal/records/hdf5_io.hpp"
#include "helpers.hpp"

// HDF5 allocates buffers of sizes it reads from the file, which a corrupt file can make huge:
// plain malloc then returns null and HDF5 reports an error, but AddressSanitizer would abort the
// test instead. Let it return null too (this hook only has an effect in sanitizer builds).
extern "C" const char* __asan_default_options() {
  return "allocator_may_return_null=1";
}

namespace demcal::records {
namespace {

using testing::make_run;
using testing::RawFile;
namespace fs = std::filesystem;

class Hdf5Errors : public testing::ScratchDir {
 protected:
  // A valid file to damage.
  std::string good_file(const std::string& name = "run.h5") {
    const std::string path = file(name);
    write_run(make_run(true), path);
    return path;
  }

  // The message of the std::runtime_error that read_run(path) throws ("" and a failure if none).
  static std::string read_error(const std::string& path) {
    try {
      static_cast<void>(read_run(path));
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    ADD_FAILURE() << "read_run(" << path << ") did not throw std::runtime_error";
    return "";
  }

  static std::string write_error(const RunRecord& run, const std::string& path) {
    try {
      write_run(run, path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    ADD_FAILURE() << "write_run(" << path << ") did not throw std::runtime_error";
    return "";
  }

  // Applies `edit` to the open file, then returns read_run's error message.
  std::string error_after(const std::function<void(hid_t)>& edit) {
    const std::string path = good_file();
    {
      const RawFile f(path);
      edit(f.id());
    }
    return read_error(path);
  }
};

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "message: " << (text)

void replace_attr_int(hid_t obj, const char* name, hid_t type, long long value) {
  ASSERT_GE(H5Adelete(obj, name), 0);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(a, 0);
  ASSERT_GE(H5Awrite(a, H5T_NATIVE_LLONG, &value), 0);
  H5Aclose(a);
  H5Sclose(space);
}

void create_doubles(hid_t loc, const char* name, const std::vector<double>& v) {
  const hsize_t n = v.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t d =
      H5Dcreate2(loc, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(d, 0);
  if (n > 0) {
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0);
  }
  H5Dclose(d);
  H5Sclose(space);
}

// ---- files that are not records ----

TEST_F(Hdf5Errors, MissingFile) {
  const std::string path = file("nope.h5");
  EXPECT_EQ(read_error(path), "cannot open records file " + path + ": no such file");
}

TEST_F(Hdf5Errors, Directory) {
  EXPECT_CONTAINS(read_error(dir_.string()), "is a directory");
}

TEST_F(Hdf5Errors, RandomBytesAreNotAnHdf5File) {
  const std::string path = file("random.h5");
  std::string bytes;
  for (const double v : testing::values(4096, 3)) bytes += static_cast<char>(v * 25.0);
  testing::spit(path, bytes);
  EXPECT_EQ(read_error(path), path + " is not an HDF5 file");
  testing::spit(path, "");
  EXPECT_EQ(read_error(path), path + " is not an HDF5 file");
}

TEST_F(Hdf5Errors, TruncatedFileGivesAClearError) {
  const std::string path = good_file();
  const std::string bytes = testing::slurp(path);
  ASSERT_GT(bytes.size(), 100000U);
  for (const double fraction : {0.99, 0.7, 0.5, 0.2, 0.01}) {
    const auto n = static_cast<std::size_t>(fraction * static_cast<double>(bytes.size()));
    const std::string cut = file("cut.h5");
    testing::spit(cut, bytes.substr(0, n));
    const std::string msg = read_error(cut);
    EXPECT_CONTAINS(msg, cut);
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

// Overwrites stretches of a valid file with garbage: the reader either still reads it (the
// damage hit raw data) or throws std::runtime_error naming the file; it must not crash or throw
// anything else. Each read runs in a child process, so that a crash is reported as a failure of
// this test, and so that what HDF5 itself leaks while giving up on a corrupt file stays there.
TEST_F(Hdf5Errors, CorruptBytesNeverCrash) {
  const std::string path = good_file();
  const std::string bytes = testing::slurp(path);
  const std::vector<double> noise = testing::values(256, 77);
  int errors = 0;
  for (std::size_t k = 0; k < 40; ++k) {
    std::string bad = bytes;
    // Denser near the start, where the superblock and most metadata live.
    const std::size_t at = (k < 20 ? k * 97 : (k * k * 1237)) % (bad.size() - 64);
    for (std::size_t i = 0; i < 64; ++i)
      bad[at + i] = static_cast<char>(static_cast<int>(noise[(k + i) % noise.size()] * 51.0));
    const std::string p = file("bad.h5");
    testing::spit(p, bad);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      int code = 0;
      try {
        static_cast<void>(read_run(p));
      } catch (const std::runtime_error& e) {
        code = std::string(e.what()).find(p) != std::string::npos ? 1 : 3;
      } catch (...) {
        code = 2;
      }
      ::_exit(code);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status)) << "reading crashed with damage at byte " << at;
    const int code = WEXITSTATUS(status);
    EXPECT_TRUE(code == 0 || code == 1)
        << "damage at byte " << at << ": "
        << (code == 3 ? "message without the path" : "not a std::runtime_error");
    errors += code == 1 ? 1 : 0;
  }
  EXPECT_GT(errors, 0);
}

// Every refusal is a ReadError, and no thread prints HDF5's error stack: a thread-safe HDF5 keeps
// the automatic printing per thread, so a second thread must turn it off for itself. The reads
// run in a child process whose stderr goes to a file.
TEST_F(Hdf5Errors, ReadErrorsFromAnyThreadPrintNothing) {
  const std::string good = good_file();
  std::string bytes = testing::slurp(good);
  bytes.resize(bytes.size() / 2);
  const std::string cut = file("half.h5");
  testing::spit(cut, bytes);
  const std::string log = file("stderr.txt");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (std::freopen(log.c_str(), "w", stderr) == nullptr) ::_exit(4);
    int failures = 0;
    auto read_bad = [&] {
      try {
        static_cast<void>(read_run(cut));
      } catch (const ReadError&) {
        return;
      } catch (...) {
      }
      ++failures;
    };
    read_bad();
    std::thread other(read_bad);
    other.join();
    std::fflush(stderr);
    ::_exit(failures == 0 ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "read_run threw something other than ReadError";
  EXPECT_EQ(testing::slurp(log), "");
}

TEST_F(Hdf5Errors, Hdf5FileWithoutSchemaVersion) {
  const std::string path = file("other.h5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  H5Fclose(f);
  const std::string msg = read_error(path);
  EXPECT_CONTAINS(msg, path);
  EXPECT_CONTAINS(msg, "missing root attribute 'schema_version'");
  EXPECT_CONTAINS(msg, "expected schema version 1");
}

// ---- schema version ----

TEST_F(Hdf5Errors, OtherSchemaVersionNamesBothVersions) {
  static_assert(kSchemaVersion == 1, "update the expected message");
  const std::string msg =
      error_after([](hid_t f) { replace_attr_int(f, "schema_version", H5T_STD_I32LE, 2); });
  EXPECT_CONTAINS(msg, "schema version 2 is not supported");
  EXPECT_CONTAINS(msg, "reads schema version 1");
}

TEST_F(Hdf5Errors, SchemaVersionZeroAndNegativeAreRefused) {
  EXPECT_CONTAINS(
      error_after([](hid_t f) { replace_attr_int(f, "schema_version", H5T_STD_I64LE, 0); }),
      "schema version 0 is not supported");
  EXPECT_CONTAINS(
      error_after([](hid_t f) { replace_attr_int(f, "schema_version", H5T_STD_I8LE, -1); }),
      "schema version -1 is not supported");
}

TEST_F(Hdf5Errors, SchemaVersionOfTheWrongType) {
  const std::string msg = error_after([](hid_t f) {
    ASSERT_GE(H5Adelete(f, "schema_version"), 0);
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a =
        H5Acreate2(f, "schema_version", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    const double one = 1.0;
    H5Awrite(a, H5T_NATIVE_DOUBLE, &one);
    H5Aclose(a);
    H5Sclose(space);
  });
  EXPECT_CONTAINS(msg, "attribute 'schema_version' of / must be an integer");
}

TEST_F(Hdf5Errors, WriterRefusesARecordOfAnotherSchemaVersion) {
  RunRecord run;
  run.schema_version = 2;
  const std::string path = file("v2.h5");
  const std::string msg = write_error(run, path);
  EXPECT_CONTAINS(msg, "schema_version 2");
  EXPECT_CONTAINS(msg, "schema version 1");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

// ---- missing and inconsistent content ----

TEST_F(Hdf5Errors, MissingSeriesDatasetNamesItsPath) {
  const std::string msg =
      error_after([](hid_t f) { ASSERT_GE(H5Ldelete(f, "/tests/iso/series/nu", H5P_DEFAULT), 0); });
  EXPECT_CONTAINS(msg, "missing dataset /tests/iso/series/nu");
}

TEST_F(Hdf5Errors, MissingSnapshotDatasetNamesItsPath) {
  const std::string msg = error_after(
      [](hid_t f) { ASSERT_GE(H5Ldelete(f, "/tests/iso/snapshots/nu0.650/vx", H5P_DEFAULT), 0); });
  EXPECT_CONTAINS(msg, "missing dataset /tests/iso/snapshots/nu0.650/vx");
}

TEST_F(Hdf5Errors, MissingCheckpointSnapshotDatasetNamesItsPath) {
  const std::string msg = error_after([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/checkpoint/snapshots/resume/radius", H5P_DEFAULT), 0);
  });
  EXPECT_CONTAINS(msg, "missing dataset /checkpoint/snapshots/resume/radius");
}

TEST_F(Hdf5Errors, MissingGroupsNameTheirPath) {
  EXPECT_CONTAINS(
      error_after([](hid_t f) { ASSERT_GE(H5Ldelete(f, "/tests/uni/series", H5P_DEFAULT), 0); }),
      "missing group /tests/uni/series");
  EXPECT_CONTAINS(
      error_after([](hid_t f) { ASSERT_GE(H5Ldelete(f, "/parameters", H5P_DEFAULT), 0); }),
      "missing group /parameters");
  EXPECT_CONTAINS(
      error_after([](hid_t f) { ASSERT_GE(H5Ldelete(f, "/tests/iso", H5P_DEFAULT), 0); }),
      "missing group /tests/iso (listed in attribute 'order' of /tests)");
}

TEST_F(Hdf5Errors, MissingAttributesNameTheirObject) {
  EXPECT_CONTAINS(error_after([](hid_t f) {
                    ASSERT_GE(H5Adelete_by_name(f, "/tests/uni/series/time", "unit", H5P_DEFAULT),
                              0);
                  }),
                  "missing attribute 'unit' of /tests/uni/series/time");
  EXPECT_CONTAINS(error_after([](hid_t f) {
                    ASSERT_GE(H5Adelete_by_name(f, "/tests/iso", "mode", H5P_DEFAULT), 0);
                  }),
                  "missing attribute 'mode' of /tests/iso");
  EXPECT_CONTAINS(error_after([](hid_t f) { ASSERT_GE(H5Adelete(f, "host"), 0); }),
                  "missing attribute 'host' of /");
  EXPECT_CONTAINS(
      error_after([](hid_t f) {
        ASSERT_GE(H5Adelete_by_name(f, "/tests/iso/snapshots/nu0.700", "lengths", H5P_DEFAULT), 0);
      }),
      "missing attribute 'lengths' of /tests/iso/snapshots/nu0.700");
  EXPECT_CONTAINS(error_after([](hid_t f) {
                    ASSERT_GE(H5Adelete_by_name(f, "/tests", "order", H5P_DEFAULT), 0);
                  }),
                  "missing attribute 'order' of /tests");
}

TEST_F(Hdf5Errors, SeriesColumnsOfUnequalLength) {
  const std::string msg = error_after([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/iso/series/p", H5P_DEFAULT), 0);
    const hid_t g = H5Gopen2(f, "/tests/iso/series", H5P_DEFAULT);
    create_doubles(g, "p", {1.0, 2.0, 3.0});
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    const char* unit = "Pa";
    const hid_t space = H5Screate(H5S_SCALAR);
    const hid_t a =
        H5Acreate_by_name(g, "p", "unit", t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, &unit);
    H5Aclose(a);
    H5Sclose(space);
    H5Tclose(t);
    H5Gclose(g);
  });
  EXPECT_CONTAINS(msg, "/tests/iso/series/p has 3 rows, /tests/iso/series/nu has 3000");
}

TEST_F(Hdf5Errors, SnapshotArraysOfUnequalLength) {
  const std::string msg = error_after([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/uni/snapshots/uni_end/fz", H5P_DEFAULT), 0);
    const hid_t g = H5Gopen2(f, "/tests/uni/snapshots/uni_end", H5P_DEFAULT);
    create_doubles(g, "fz", std::vector<double>(39, 0.0));
    H5Gclose(g);
  });
  EXPECT_CONTAINS(msg, "/tests/uni/snapshots/uni_end/fz has 39 values");
  EXPECT_CONTAINS(msg, "/tests/uni/snapshots/uni_end/x has 40");
}

TEST_F(Hdf5Errors, UnlistedSeriesDatasetIsRefused) {
  const std::string msg = error_after([](hid_t f) {
    const hid_t g = H5Gopen2(f, "/tests/uni/series", H5P_DEFAULT);
    create_doubles(g, "extra", std::vector<double>(5, 1.0));
    H5Gclose(g);
  });
  EXPECT_CONTAINS(msg, "/tests/uni/series/extra is not listed in attribute 'columns'");
}

TEST_F(Hdf5Errors, CompleteMustBeZeroOrOne) {
  const std::string msg = error_after([](hid_t f) {
    const hid_t g = H5Gopen2(f, "/tests/iso", H5P_DEFAULT);
    replace_attr_int(g, "complete", H5T_STD_I32LE, 7);
    H5Gclose(g);
  });
  EXPECT_CONTAINS(msg, "attribute 'complete' of /tests/iso must be 0 or 1, found 7");
}

TEST_F(Hdf5Errors, DatasetWhereAGroupBelongs) {
  const std::string msg = error_after([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/uni/series", H5P_DEFAULT), 0);
    create_doubles(f, "/tests/uni/series", {1.0});
  });
  EXPECT_CONTAINS(msg, "/tests/uni/series is not a group");
}

// ---- what the writer refuses, leaving an existing file intact ----

TEST_F(Hdf5Errors, FailedWriteLeavesTheOldFileIntactAndNoTemporary) {
  const std::string path = good_file();
  const std::string before = testing::slurp(path);
  struct Case {
    const char* what;
    std::function<void(RunRecord&)> spoil;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"slash in a test name", [](RunRecord& r) { r.tests[1].name = "iso/a"; },
       "test name 'iso/a' contains the character '/'; names are 1 to 64 characters"},
      {"empty test name", [](RunRecord& r) { r.tests[1].name = ""; }, "test name '' is empty"},
      {"dot test name", [](RunRecord& r) { r.tests[1].name = std::string("."); },
       "test name '.' starts with '.'"},
      {"duplicate test", [](RunRecord& r) { r.tests[1].name = "uni"; },
       "duplicate test name 'uni'"},
      {"slash in a snapshot name", [](RunRecord& r) { r.tests[1].snapshots[0].name = "a/b"; },
       "test 'iso': snapshot name 'a/b' contains the character '/'"},
      {"duplicate snapshot",
       [](RunRecord& r) { r.tests[1].snapshots[1].name = r.tests[1].snapshots[0].name; },
       "duplicate snapshot name 'nu0.700'"},
      {"short snapshot array", [](RunRecord& r) { r.tests[1].snapshots[1].vy.pop_back(); },
       "array vy has 1999 values, x has 2000"},
      {"slash in a column name",
       [](RunRecord& r) {
         TestRecord t;
         t.name = "new";
         t.mode = Mode::kCustom;
         t.series.add_column("p/q", "1");
         r.tests.push_back(t);
       },
       "test 'new': series column name 'p/q' contains the character '/'"},
      {"slash in the checkpoint name", [](RunRecord& r) { r.checkpoint->name = "x/y"; },
       "checkpoint name 'x/y' contains the character '/'"},
      {"NUL in a string", [](RunRecord& r) { r.host = std::string("a\0b", 3); },
       "attribute 'host' of / 'a\\x00b' contains the control character \\x00"},
      {"line break in the host", [](RunRecord& r) { r.host = "a\n[evil]"; },
       "attribute 'host' of / 'a\\x0a[evil]' contains the control character \\x0a"},
      {"version of 300 bytes", [](RunRecord& r) { r.demcal_version = std::string(300, 'v'); },
       "attribute 'demcal_version' of / '"},
      {"empty parameter name", [](RunRecord& r) { r.parameters[""] = 1.0; },
       "parameters has an entry with an empty name"},
  };
  for (const Case& c : cases) {
    RunRecord run = make_run(true);
    run.host = "new";
    c.spoil(run);
    const std::string msg = write_error(run, path);
    EXPECT_CONTAINS(msg, "cannot write records file " + path + ": ") << c.what;
    EXPECT_CONTAINS(msg, c.message) << c.what;
    EXPECT_FALSE(fs::exists(path + ".tmp")) << c.what;
    EXPECT_TRUE(testing::slurp(path) == before) << c.what << ": the old file changed";
  }
  EXPECT_EQ(read_run(path).host, make_run(true).host);
}

TEST_F(Hdf5Errors, TemporaryThatCannotBeCreatedLeavesTheOldFileIntact) {
  const std::string path = good_file();
  const std::string before = testing::slurp(path);
  fs::create_directory(path + ".tmp");  // blocks the temporary file
  const std::string msg = write_error(make_run(false), path);
  EXPECT_CONTAINS(msg, "cannot create " + path + ".tmp");
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_TRUE(testing::slurp(path) == before) << "the old file changed";
  EXPECT_TRUE(fs::is_directory(path + ".tmp")) << "removed something it did not create";
}

TEST_F(Hdf5Errors, RenameOntoADirectoryFailsAndRemovesTheTemporary) {
  const std::string path = file("taken");
  fs::create_directory(path);
  fs::create_directory(path + "/inside");  // a non-empty directory cannot be replaced
  const std::string msg = write_error(make_run(false), path);
  EXPECT_CONTAINS(msg, "cannot rename " + path + ".tmp to " + path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_TRUE(fs::is_directory(path + "/inside"));
}

// A write that the system refuses midway gives one line with the file and the system's reason
// (here the file size limit, EFBIG; a full disk gives ENOSPC the same way), never HDF5's byte
// counts; the temporary is removed and the old file left as it was. HDF5 lets go of the failed
// file: once the limit is lifted, the next write to the same path succeeds. Run in a child, whose
// limit and signal disposition stay there.
TEST_F(Hdf5Errors, WriteRefusedByTheSystemNamesTheFileAndTheReason) {
  const std::string path = file("run.h5");
  RunRecord old_run;
  old_run.host = "old";
  write_run(old_run, path);
  const std::string before = testing::slurp(path);
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    std::string report;
    std::signal(SIGXFSZ, SIG_IGN);  // the write then fails with EFBIG instead of killing us
    rlimit lim{};
    ::getrlimit(RLIMIT_FSIZE, &lim);
    const rlim_t hard = lim.rlim_max;
    lim.rlim_cur = before.size() + 16384;  // room for the old file, not for the new one
    if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(4);
    try {
      write_run(make_run(true), path);
      report = "no error";
    } catch (const std::runtime_error& e) {
      report = e.what();
    }
    report += fs::exists(path + ".tmp") ? "|tmp left" : "|no tmp";
    lim.rlim_cur = hard;
    ::setrlimit(RLIMIT_FSIZE, &lim);
    try {
      write_run(make_run(false), path);
      report += "|rewritten";
    } catch (const std::runtime_error& e) {
      report += std::string("|") + e.what();
    }
    if (::write(fds[1], report.data(), report.size()) != static_cast<ssize_t>(report.size()))
      ::_exit(5);
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string report;
  char buf[512];
  for (ssize_t n = 0; (n = ::read(fds[0], buf, sizeof buf)) > 0;)
    report.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  const std::string first = report.substr(0, report.find('|'));
  EXPECT_EQ(first, "cannot write records file " + path + ": " + path + ".tmp: File too large");
  EXPECT_CONTAINS(report, "|no tmp|");
  EXPECT_CONTAINS(report, "|rewritten");
  // The failed write left the old file; the child's later write replaced it.
  EXPECT_EQ(read_run(path).host, make_run(false).host);
}

// The old file is untouched by a write that the system refuses (checked before any later write).
TEST_F(Hdf5Errors, WriteRefusedByTheSystemLeavesTheOldFile) {
  const std::string path = file("run.h5");
  RunRecord old_run;
  old_run.host = "old";
  write_run(old_run, path);
  const std::string before = testing::slurp(path);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{};
    ::getrlimit(RLIMIT_FSIZE, &lim);
    lim.rlim_cur = before.size() + 16384;
    if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(4);
    try {
      write_run(make_run(true), path);
    } catch (const std::runtime_error&) {
      ::_exit(0);
    }
    ::_exit(3);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "the write did not fail";
  EXPECT_TRUE(testing::slurp(path) == before) << "the old file changed";
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(read_run(path).host, "old");
}

TEST_F(Hdf5Errors, MissingDirectory) {
  const std::string path = file("no/such/dir/run.h5");
  const std::string msg = write_error(make_run(false), path);
  EXPECT_CONTAINS(msg, file("no/such/dir") + " does not exist");
  testing::spit(file("plain"), "x");
  EXPECT_CONTAINS(write_error(make_run(false), file("plain/run.h5")),
                  file("plain") + " is not a directory");
}

// ---- a file written the way another code would write it with h5py ----

// h5py defaults differ from ours: 64-bit integers, numpy booleans as an enum, and often
// fixed-length byte strings (numpy 'S'); float32 or big-endian data, compressed datasets;
// integer-valued parameters; no "numbers", "strings" or "snapshots" groups.
TEST_F(Hdf5Errors, ReadsAFileInH5pyStyle) {
  const std::string path = file("h5py.h5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t scalar = H5Screate(H5S_SCALAR);
  auto int64_attr = [&](hid_t loc, const char* name, long long v) {
    const hid_t a = H5Acreate2(loc, name, H5T_STD_I64LE, scalar, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_LLONG, &v);
    H5Aclose(a);
  };
  auto fixed_string_attr = [&](hid_t loc, const char* name, const std::string& v) {
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, v.empty() ? 1 : v.size());
    H5Tset_strpad(t, H5T_STR_NULLPAD);
    const hid_t a = H5Acreate2(loc, name, t, scalar, H5P_DEFAULT, H5P_DEFAULT);
    std::string padded = v;
    padded.resize(v.empty() ? 1 : v.size(), '\0');
    H5Awrite(a, t, padded.data());
    H5Aclose(a);
    H5Tclose(t);
  };
  auto vlen_string_attr = [&](hid_t loc, const char* name, const char* v) {
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    const hid_t a = H5Acreate2(loc, name, t, scalar, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, &v);
    H5Aclose(a);
    H5Tclose(t);
  };
  auto fixed_string_list = [&](hid_t loc, const char* name, const std::vector<std::string>& v) {
    std::size_t width = 1;
    for (const auto& s : v) width = std::max(width, s.size());
    std::string buf;
    for (const auto& s : v) buf += s + std::string(width - s.size(), '\0');
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, width);
    H5Tset_strpad(t, H5T_STR_NULLPAD);
    const hsize_t n = v.size();
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t a = H5Acreate2(loc, name, t, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, buf.data());
    H5Aclose(a);
    H5Sclose(space);
    H5Tclose(t);
  };
  auto double3_attr = [&](hid_t loc, const char* name, std::array<double, 3> v) {
    const hsize_t three = 3;
    const hid_t space = H5Screate_simple(1, &three, nullptr);
    const hid_t a = H5Acreate2(loc, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_DOUBLE, v.data());
    H5Aclose(a);
    H5Sclose(space);
  };

  int64_attr(f, "schema_version", 1);
  fixed_string_attr(f, "demcal_version", "lammps-2Aug2023");
  vlen_string_attr(f, "config_text", "pair_style granular\n");
  int64_attr(f, "seed", 12345);
  fixed_string_attr(f, "start_time", "");
  fixed_string_attr(f, "end_time", "");
  vlen_string_attr(f, "host", "laptop");
  const hid_t params = H5Gcreate2(f, "parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  int64_attr(params, "N", 9261);
  H5Gclose(params);
  const hid_t tests = H5Gcreate2(f, "tests", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  fixed_string_list(tests, "order", {"iso"});
  const hid_t iso = H5Gcreate2(tests, "iso", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  fixed_string_attr(iso, "mode", "iso");
  double3_attr(iso, "direction", {1.0, 1.0, 1.0});
  fixed_string_attr(iso, "start_state", "");
  {
    // h5py's boolean: enum int8 {FALSE = 0, TRUE = 1}.
    const hid_t t = H5Tenum_create(H5T_NATIVE_INT8);
    signed char v0 = 0;
    signed char v1 = 1;
    H5Tenum_insert(t, "FALSE", &v0);
    H5Tenum_insert(t, "TRUE", &v1);
    const hid_t a = H5Acreate2(iso, "complete", t, scalar, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, &v1);
    H5Aclose(a);
    H5Tclose(t);
  }
  const hid_t series = H5Gcreate2(iso, "series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  fixed_string_list(series, "columns", {"p", "nu"});
  {
    const hsize_t n = 3;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const float p[3] = {0.0F, 0.5F, 1.25F};
    const hid_t dp =
        H5Dcreate2(series, "p", H5T_IEEE_F32LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(dp, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, p);
    fixed_string_attr(dp, "unit", "Pa");
    H5Dclose(dp);
    const double nu[3] = {0.60, 0.62, 0.64};
    // Chunked and gzip-compressed, as h5py's compression="gzip" writes it.
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    const hsize_t chunk = 2;
    H5Pset_chunk(dcpl, 1, &chunk);
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 4);
    const hid_t dn =
        H5Dcreate2(series, "nu", H5T_IEEE_F64BE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    H5Pclose(dcpl);
    H5Dwrite(dn, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, nu);
    vlen_string_attr(dn, "unit", "1");
    H5Dclose(dn);
    H5Sclose(space);
  }
  H5Gclose(series);
  H5Gclose(iso);
  H5Gclose(tests);
  H5Sclose(scalar);
  H5Fclose(f);

  RunRecord run;
  ASSERT_NO_THROW(run = read_run(path));
  EXPECT_EQ(run.schema_version, 1);
  EXPECT_EQ(run.demcal_version, "lammps-2Aug2023");
  EXPECT_EQ(run.config_text, "pair_style granular\n");
  EXPECT_EQ(run.seed, 12345U);
  EXPECT_EQ(run.start_time, "");
  EXPECT_EQ(run.host, "laptop");
  EXPECT_EQ(run.parameters.at("N"), 9261.0);
  ASSERT_EQ(run.tests.size(), 1U);
  const TestRecord& t = run.tests[0];
  EXPECT_EQ(t.name, "iso");
  EXPECT_EQ(t.mode, Mode::kIso);
  EXPECT_TRUE(t.complete);
  EXPECT_TRUE(t.numbers.empty());
  EXPECT_TRUE(t.strings.empty());
  EXPECT_TRUE(t.snapshots.empty());
  ASSERT_EQ(t.series.columns().size(), 2U);
  EXPECT_EQ(t.series.columns()[0].name, "p");
  EXPECT_EQ(t.series.at("p").unit, "Pa");
  EXPECT_EQ(t.series.at("p").values, (std::vector<double>{0.0, 0.5, 1.25}));
  EXPECT_EQ(t.series.at("nu").values, (std::vector<double>{0.60, 0.62, 0.64}));
  EXPECT_FALSE(run.checkpoint.has_value());
}

}  // namespace
}  // namespace demcal::records
