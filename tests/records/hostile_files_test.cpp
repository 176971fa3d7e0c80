// Records files from someone else are untrusted: what read_run refuses before reading any value
// (links, storage that lies outside the file or about its size, filters, odd types), each built
// here by hand with the HDF5 C API, and the files of the same shape that it still reads.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "demcal/common/memory.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/names.hpp"
#include "helpers.hpp"

namespace demcal::records {
namespace {

using testing::make_run;
using testing::RawFile;
namespace fs = std::filesystem;

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "message: " << (text)

class HostileFiles : public testing::ScratchDir {
 protected:
  // A valid file (make_run) edited by `edit`; its path.
  std::string edited(const std::function<void(hid_t)>& edit, const std::string& name = "run.h5") {
    const std::string path = file(name);
    write_run(make_run(true), path);
    {
      const RawFile f(path);
      edit(f.id());
    }
    return path;
  }

  // read_run's ReadError message ("" and a failure when it reads the file).
  static std::string refusal(const std::string& path, const ReadOptions& options = {}) {
    try {
      static_cast<void>(read_run(path, options));
    } catch (const ReadError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      return msg;
    }
    ADD_FAILURE() << "read_run(" << path << ") read the file";
    return "";
  }
};

// The attribute unit = "1" (variable-length string) of a series dataset.
void put_dimensionless_unit(hid_t d) {
  const hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, H5T_VARIABLE);
  const hid_t scalar = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(d, "unit", str, scalar, H5P_DEFAULT, H5P_DEFAULT);
  const char* unit = "1";
  H5Awrite(a, str, &unit);
  H5Aclose(a);
  H5Sclose(scalar);
  H5Tclose(str);
}

// A 1-D double dataset of `n` values at `path` made with `dcpl`, replacing the link there; the
// values 0, 1, 2, ... are written to the first `written` of them (through a hyperslab).
void put_column(hid_t f, const char* path, hsize_t n, hid_t dcpl, hsize_t written) {
  if (H5Lexists(f, path, H5P_DEFAULT) > 0) {
    ASSERT_GE(H5Ldelete(f, path, H5P_DEFAULT), 0);
  }
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t d = H5Dcreate2(f, path, H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  ASSERT_GE(d, 0) << path;
  if (written > 0) {
    std::vector<double> v(written);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<double>(i);
    const hsize_t start = 0;
    ASSERT_GE(H5Sselect_hyperslab(space, H5S_SELECT_SET, &start, nullptr, &written, nullptr), 0);
    const hid_t mem = H5Screate_simple(1, &written, nullptr);
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, v.data()), 0);
    H5Sclose(mem);
  }
  put_dimensionless_unit(d);
  H5Dclose(d);
  H5Sclose(space);
}

hid_t new_dcpl() {
  return H5Pcreate(H5P_DATASET_CREATE);
}

// ---- links ----

TEST_F(HostileFiles, ExternalLinkIsRefusedBeforeItIsFollowed) {
  const std::string other = file("other.h5");
  write_run(make_run(false), other);
  const std::string path = edited([&](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/iso/snapshots/nu0.700", H5P_DEFAULT), 0);
    ASSERT_GE(H5Lcreate_external(other.c_str(), "/tests/iso/snapshots/nu0.650", f,
                                 "/tests/iso/snapshots/nu0.700", H5P_DEFAULT, H5P_DEFAULT),
              0);
  });
  EXPECT_EQ(refusal(path), path + ": /tests/iso/snapshots/nu0.700 is an external link to " + other +
                               ":/tests/iso/snapshots/nu0.650; records files use hard links only");
}

TEST_F(HostileFiles, SoftLinkIsRefused) {
  const std::string path = edited([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/iso/series/nu", H5P_DEFAULT), 0);
    ASSERT_GE(
        H5Lcreate_soft("/tests/uni/series/nu", f, "/tests/iso/series/nu", H5P_DEFAULT, H5P_DEFAULT),
        0);
  });
  EXPECT_EQ(refusal(path), path +
                               ": /tests/iso/series/nu is a soft link to /tests/uni/series/nu; "
                               "records files use hard links only");
}

hid_t refuse_traversal(const char*, hid_t, const void*, size_t, hid_t, hid_t) {
  return -1;
}

TEST_F(HostileFiles, UserDefinedLinkIsRefused) {
  static const H5L_class_t kClass = {H5L_LINK_CLASS_T_VERS,
                                     static_cast<H5L_type_t>(99),
                                     "demcal test link",
                                     nullptr,
                                     nullptr,
                                     nullptr,
                                     refuse_traversal,
                                     nullptr,
                                     nullptr};
  if (H5Lis_registered(static_cast<H5L_type_t>(99)) <= 0) {
    ASSERT_GE(H5Lregister(&kClass), 0);
  }
  const std::string path = edited([](hid_t f) {
    const char data[] = "somewhere";
    ASSERT_GE(H5Lcreate_ud(f, "/tests/iso/strings/elsewhere", static_cast<H5L_type_t>(99), data,
                           sizeof data, H5P_DEFAULT, H5P_DEFAULT),
              0);
  });
  EXPECT_EQ(refusal(path), path +
                               ": /tests/iso/strings/elsewhere is a user-defined link (type 99); "
                               "records files use hard links only");
}

TEST_F(HostileFiles, ObjectLinkedTwiceIsRefused) {
  // A second name for a test (outside the order too: the links come first).
  const std::string twice = edited([](hid_t f) {
    ASSERT_GE(H5Lcreate_hard(f, "/tests/iso", f, "/tests/iso2", H5P_DEFAULT, H5P_DEFAULT), 0);
  });
  EXPECT_EQ(refusal(twice), twice +
                                ": /tests/iso2 links to the object already linked as /tests/iso; "
                                "records files link every object once");
  // A cycle back to the root.
  const std::string cycle = edited(
      [](hid_t f) {
        ASSERT_GE(H5Lcreate_hard(f, "/", f, "/tests/iso/strings/loop", H5P_DEFAULT, H5P_DEFAULT),
                  0);
      },
      "cycle.h5");
  EXPECT_EQ(refusal(cycle), cycle +
                                ": /tests/iso/strings/loop links to the object already linked as "
                                "/; records files link every object once");
}

TEST_F(HostileFiles, GroupsNestedTooDeepAreRefused) {
  const std::string path = edited([](hid_t f) {
    std::string at = "/tests/iso/numbers";
    for (int i = 0; i < 40; ++i) {
      at += "/g";
      const hid_t g = H5Gcreate2(f, at.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
      ASSERT_GE(g, 0);
      H5Gclose(g);
    }
  });
  const std::string msg = refusal(path);
  EXPECT_CONTAINS(msg, path + ": /tests/iso/numbers/g/g/g/");
  EXPECT_CONTAINS(msg, " is nested more than 32 groups deep");
}

// ---- storage that reads other files ----

TEST_F(HostileFiles, ExternalStorageIsRefusedAndNothingOfTheFileIsRead) {
  // A column whose values are the bytes of another file the reader can read.
  const std::string secret = file("secret.txt");
  testing::spit(secret, "password=hunter2 and more bytes to fill forty\n");
  const std::string path = edited([&](hid_t f) {
    const hid_t dcpl = new_dcpl();
    ASSERT_GE(H5Pset_external(dcpl, secret.c_str(), 0, 5 * sizeof(double)), 0);
    put_column(f, "/tests/uni/series/p_star", 5, dcpl, 0);
    H5Pclose(dcpl);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/uni/series/p_star is stored in the external "
                               "file '" +
                               secret + "'; records files keep their data inside");
}

TEST_F(HostileFiles, ExternalStorageInASystemFileIsRefused) {
  if (!fs::exists("/etc/hostname")) GTEST_SKIP() << "no /etc/hostname";
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    ASSERT_GE(H5Pset_external(dcpl, "/etc/hostname", 0, H5F_UNLIMITED), 0);
    put_column(f, "/tests/uni/series/p_star", 5, dcpl, 0);
    H5Pclose(dcpl);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/uni/series/p_star is stored in the external "
                               "file '/etc/hostname'; records files keep their data inside");
}

TEST_F(HostileFiles, VirtualDatasetIsRefused) {
  const std::string other = file("other.h5");
  write_run(make_run(false), other);
  const std::string path = edited([&](hid_t f) {
    const hsize_t n = 5;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t dcpl = new_dcpl();
    ASSERT_GE(H5Pset_virtual(dcpl, space, other.c_str(), "/tests/uni/series/nu", space), 0);
    put_column(f, "/tests/uni/series/nu", 5, dcpl, 0);
    H5Pclose(dcpl);
    H5Sclose(space);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/uni/series/nu is a virtual dataset (mapped "
                               "from '" +
                               other + "'); records files keep their data inside");
}

// ---- storage that cannot hold what the dataset claims ----

TEST_F(HostileFiles, ContiguousColumnWithoutStorageIsRefused) {
  // 2^24 rows claimed, none stored: HDF5 would read 128 MiB of fill values per column.
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    ASSERT_GE(H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_LATE), 0);
    for (const char* c : {"/tests/uni/series/time", "/tests/uni/series/nu",
                          "/tests/uni/series/p_star", "/tests/uni/series/eps_zz"})
      put_column(f, c, hsize_t{1} << 24, dcpl, 0);
    H5Pclose(dcpl);
  });
  EXPECT_LT(fs::file_size(path), 1U << 20);
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/uni/series/eps_zz claims 16777216 values but has "
                               "no storage in the file (it would read as fill values)");
}

TEST_F(HostileFiles, ChunkedColumnWithMissingChunksIsRefused) {
  // 3000 rows in chunks of 100, only the first 1000 rows written: 10 of 30 chunks stored.
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    const hsize_t chunk = 100;
    ASSERT_GE(H5Pset_chunk(dcpl, 1, &chunk), 0);
    put_column(f, "/tests/iso/series/nu", 3000, dcpl, 1000);
    H5Pclose(dcpl);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/iso/series/nu claims 3000 values in 30 chunks "
                               "but stores 10 (missing chunks would read as fill values)");
}

TEST_F(HostileFiles, FiltersOtherThanDeflateShuffleAndFletcherAreRefused) {
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    const hsize_t chunk = 1000;
    ASSERT_GE(H5Pset_chunk(dcpl, 1, &chunk), 0);
    ASSERT_GE(H5Pset_scaleoffset(dcpl, H5Z_SO_FLOAT_DSCALE, 2), 0);
    put_column(f, "/tests/iso/series/nu", 3000, dcpl, 3000);
    H5Pclose(dcpl);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/iso/series/nu uses the HDF5 filter 6 "
                               "('scaleoffset'); the reader takes deflate, shuffle and "
                               "fletcher32");
}

TEST_F(HostileFiles, NumericTypesOfUnusualSizeAreRefused) {
  const std::string path = edited([](hid_t f) {
    ASSERT_GE(H5Ldelete(f, "/tests/uni/series/nu", H5P_DEFAULT), 0);
    const hid_t t = H5Tcopy(H5T_STD_I64LE);
    ASSERT_GE(H5Tset_size(t, 16), 0);
    const hsize_t n = 5;
    const hid_t space = H5Screate_simple(1, &n, nullptr);
    const hid_t d =
        H5Dcreate2(f, "/tests/uni/series/nu", t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(d, 0);
    const long long v[5] = {1, 2, 3, 4, 5};
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, v), 0);
    put_dimensionless_unit(d);
    H5Dclose(d);
    H5Sclose(space);
    H5Tclose(t);
  });
  EXPECT_EQ(refusal(path), path +
                               ": dataset /tests/uni/series/nu has an integer type of 16 bytes; "
                               "the reader takes 1 to 8");
}

// ---- names, modes and units ----

// Replaces attribute `name` of the object at `obj` by a variable-length string (one, or a list).
void set_strings(hid_t f, const char* obj, const char* name, const std::vector<std::string>& v,
                 bool list) {
  if (H5Aexists_by_name(f, obj, name, H5P_DEFAULT) > 0) {
    ASSERT_GE(H5Adelete_by_name(f, obj, name, H5P_DEFAULT), 0);
  }
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  const hsize_t n = v.size();
  const hid_t space = list ? H5Screate_simple(1, &n, nullptr) : H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate_by_name(f, obj, name, t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(a, 0);
  std::vector<const char*> p;
  for (const std::string& x : v) p.push_back(x.c_str());
  ASSERT_GE(H5Awrite(a, t, p.data()), 0);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(t);
}

void set_string(hid_t f, const char* obj, const char* name, const std::string& v) {
  set_strings(f, obj, name, {v}, false);
}

const char* const kRule =
    "; names are 1 to 64 characters from A-Z a-z 0-9 _ . + -, the first a letter, digit or _";

// Names that would be code in a shell, gnuplot, TOML or CSV, with what the reader says of them.
struct BadName {
  std::string name;
  std::string quoted;  // as the message shows it (common::printable)
  std::string why;
};
const std::vector<BadName>& bad_names() {
  static const std::vector<BadName> v = {
      {"a`id`", "a`id`", "contains the character '`'"},
      {"$(id)", "$(id)", "contains the character '$'"},
      {"it's", "it's", "contains the character '''"},
      {"'''", "'''", "contains the character '''"},
      {"say\"hi\"", "say\"hi\"", "contains the character '\"'"},
      {"two\nlines", "two\\x0alines", "contains the byte \\x0a"},
      {"a,b", "a,b", "contains the character ','"},
      {"a/b", "a/b", "contains the character '/'"},
      {std::string(80, 'x'), std::string(80, 'x'), "is 80 characters long, more than 64"},
      {"-rf", "-rf", "starts with '-'"},
  };
  return v;
}

TEST_F(HostileFiles, BadTestNamesAreRefused) {
  for (const BadName& b : bad_names()) {
    const std::string path = edited([&](hid_t f) {
      if (b.name.find('/') == std::string::npos) {
        ASSERT_GE(
            H5Lmove(f, "/tests/iso", f, ("/tests/" + b.name).c_str(), H5P_DEFAULT, H5P_DEFAULT), 0);
      }
      set_strings(f, "/tests", "order", {"uni", b.name, "d2_nu0.700", "a.custom.test"}, true);
    });
    EXPECT_EQ(refusal(path),
              path + ": attribute 'order' of /tests: test name '" + b.quoted + "' " + b.why + kRule)
        << b.name;
  }
}

TEST_F(HostileFiles, BadSnapshotAndColumnNamesAreRefused) {
  const BadName& b = bad_names()[0];
  const std::string snap = edited([&](hid_t f) {
    ASSERT_GE(H5Lmove(f, "/tests/iso/snapshots/empty", f,
                      ("/tests/iso/snapshots/" + b.name).c_str(), H5P_DEFAULT, H5P_DEFAULT),
              0);
    set_strings(f, "/tests/iso/snapshots", "order", {"nu0.700", "nu0.650", b.name}, true);
  });
  EXPECT_EQ(refusal(snap), snap + ": attribute 'order' of /tests/iso/snapshots: snapshot name '" +
                               b.quoted + "' " + b.why + kRule);
  const BadName& c = bad_names()[5];  // a newline
  const std::string col = edited(
      [&](hid_t f) {
        ASSERT_GE(H5Lmove(f, "/tests/uni/series/nu", f, ("/tests/uni/series/" + c.name).c_str(),
                          H5P_DEFAULT, H5P_DEFAULT),
                  0);
        set_strings(f, "/tests/uni/series", "columns", {"time", c.name, "p_star", "eps_zz"}, true);
      },
      "col.h5");
  EXPECT_EQ(refusal(col), col + ": attribute 'columns' of /tests/uni/series: column name '" +
                              c.quoted + "' " + c.why + kRule);
}

TEST_F(HostileFiles, BadStartStateAndCheckpointNameAreRefused) {
  const std::string start =
      edited([](hid_t f) { set_string(f, "/tests/uni", "start_state", "x;rm"); });
  EXPECT_EQ(refusal(start), start +
                                ": attribute 'start_state' of /tests/uni: snapshot name 'x;rm' "
                                "contains the character ';'" +
                                kRule);
  const std::string cp =
      edited([](hid_t f) { set_string(f, "/checkpoint", "name", "d3\"]\n[x]"); }, "cp.h5");
  EXPECT_EQ(refusal(cp), cp +
                             ": attribute 'name' of /checkpoint: test name 'd3\"]\\x0a[x]' "
                             "contains the character '\"'" +
                             kRule);
}

// The file's string is the one place a mode can be misspelt: the reader maps it through the
// schema's table and refuses any other, empty included, in one line naming file, test and
// attribute.
TEST_F(HostileFiles, UnknownModeIsRefused) {
  const std::string path = edited([](hid_t f) { set_string(f, "/tests/iso", "mode", "iso`id`"); });
  EXPECT_EQ(refusal(path), path +
                               ": attribute 'mode' of /tests/iso: mode 'iso`id`' is not one of "
                               "prepare, iso, uni, d2, d3 or custom");
  for (const std::string bad : {"D2x", "", "d2 ", "iso\n"}) {
    const std::string p =
        edited([&](hid_t f) { set_string(f, "/tests/d2_nu0.700", "mode", bad); }, "bad_mode.h5");
    EXPECT_EQ(refusal(p), p + ": attribute 'mode' of /tests/d2_nu0.700: mode '" +
                              demcal::common::printable(bad) +
                              "' is not one of prepare, iso, uni, d2, d3 or custom");
  }
  // Every mode of the schema in capitals (case counts), in the checkpoint too: one line naming
  // the file and the HDF5 path.
  for (const ModeName& m : kModes) {
    std::string upper(m.name);
    for (char& c : upper)
      if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
    for (const std::string where : {"/tests/d2_nu0.700", "/checkpoint"}) {
      const std::string file_name = upper + (where == "/checkpoint" ? "_cp.h5" : ".h5");
      const std::string p =
          edited([&](hid_t f) { set_string(f, where.c_str(), "mode", upper.c_str()); }, file_name);
      EXPECT_EQ(refusal(p), p + ": attribute 'mode' of " + where + ": mode '" + upper +
                                "' is not one of prepare, iso, uni, d2, d3 or custom");
    }
  }
}

TEST_F(HostileFiles, UnitsWithControlCharactersOrTooLongAreRefused) {
  const std::string esc =
      edited([](hid_t f) { set_string(f, "/tests/uni/series/nu", "unit", "Pa\x1b[2J"); });
  EXPECT_EQ(refusal(esc), esc +
                              ": attribute 'unit' of /tests/uni/series/nu: unit 'Pa\\x1b[2J' "
                              "contains the control character \\x1b");
  const std::string c1 = edited(
      [](hid_t f) {
        set_string(f, "/tests/uni/series/nu", "unit",
                   "m\xc2\x9b"
                   "2J");
      },
      "c1.h5");
  EXPECT_EQ(refusal(c1), c1 + ": attribute 'unit' of /tests/uni/series/nu: unit 'm\\xc2\\x9b2J' "
                              "contains the control character \\xc2\\x9b");
  const std::string longer =
      edited([](hid_t f) { set_string(f, "/tests/uni/series/nu", "unit", std::string(65, 'm')); },
             "long.h5");
  EXPECT_EQ(refusal(longer), longer + ": attribute 'unit' of /tests/uni/series/nu: unit '" +
                                 std::string(65, 'm') + "' is 65 bytes long, more than 64");
}

// The run's version, host and times reach the parameter file's provenance and the report: short
// single lines only (a 100 kB version once made `fit` write a parameter file its own reader
// refused).
TEST_F(HostileFiles, LongOrMultiLineHeaderTextsAreRefused) {
  const std::string version = edited(
      [](hid_t f) { set_string(f, "/", "demcal_version", std::string(100000, 'v')); }, "v.h5");
  EXPECT_NE(refusal(version).find(version + ": attribute 'demcal_version' of / 'vvv"),
            std::string::npos);
  EXPECT_NE(refusal(version).find("' is 100000 bytes long, more than 256"), std::string::npos);
  const std::string host =
      edited([](hid_t f) { set_string(f, "/", "host", "x\n[evil]\nkey = 1"); }, "host.h5");
  EXPECT_EQ(refusal(host), host +
                               ": attribute 'host' of / 'x\\x0a[evil]\\x0akey = 1' contains "
                               "the control character \\x0a");
}

// The writer refuses what the reader would, before it creates any file.
TEST_F(HostileFiles, WriterRefusesBadNamesModesAndUnits) {
  const std::string path = file("out.h5");
  auto refused = [&](const std::function<void(RunRecord&)>& spoil) {
    RunRecord run = make_run(true);
    spoil(run);
    try {
      write_run(run, path);
    } catch (const std::runtime_error& e) {
      EXPECT_FALSE(fs::exists(path));
      EXPECT_FALSE(fs::exists(path + ".tmp"));
      return std::string(e.what());
    }
    ADD_FAILURE() << "written";
    return std::string();
  };
  const std::string prefix = "cannot write records file " + path + ": ";
  for (const BadName& b : bad_names()) {
    EXPECT_EQ(refused([&](RunRecord& r) { r.tests[1].name = b.name; }),
              prefix + "test name '" + b.quoted + "' " + b.why + kRule);
    EXPECT_EQ(refused([&](RunRecord& r) { r.tests[1].snapshots[2].name = b.name; }),
              prefix + "test 'iso': snapshot name '" + b.quoted + "' " + b.why + kRule);
    EXPECT_EQ(refused([&](RunRecord& r) {
                TestRecord t;
                t.name = "extra";
                t.mode = Mode::kCustom;
                t.series.add_column(b.name, "1");
                r.tests.push_back(t);
              }),
              prefix + "test 'extra': series column name '" + b.quoted + "' " + b.why + kRule);
    EXPECT_EQ(refused([&](RunRecord& r) { r.tests[0].start_state = b.name; }),
              prefix + "test 'uni': start_state '" + b.quoted + "' " + b.why + kRule);
    EXPECT_EQ(refused([&](RunRecord& r) { r.checkpoint->name = b.name; }),
              prefix + "checkpoint name '" + b.quoted + "' " + b.why + kRule);
  }
  // A misspelt mode no longer compiles; only a cast makes a Mode without a name to write.
  EXPECT_EQ(refused([](RunRecord& r) { r.tests[2].mode = static_cast<Mode>(kModes.size()); }),
            prefix + "test 'd2_nu0.700': mode 6 is not one of the 6 modes of the schema");
  EXPECT_EQ(refused([](RunRecord& r) { r.checkpoint->mode = static_cast<Mode>(-1); }),
            prefix + "checkpoint 'd3_nu0.650': mode -1 is not one of the 6 modes of the schema");
  EXPECT_EQ(refused([](RunRecord& r) {
              TestRecord t;
              t.name = "extra";
              t.mode = Mode::kCustom;
              t.series.add_column("p", "Pa\r");
              r.tests.push_back(t);
            }),
            prefix +
                "test 'extra': series column 'p': unit 'Pa\\x0d' contains the control "
                "character \\x0d");
}

// Names at the edges of the set, units with UTF-8 and punctuation, and every mode round-trip.
TEST_F(HostileFiles, NamesAtTheEdgesOfTheSetAreWrittenAndRead) {
  RunRecord run;
  int i = 0;
  for (const ModeName& m : kModes) {
    TestRecord t;
    t.name = std::string(m.name) + "_" + std::to_string(i++);
    t.mode = m.mode;
    run.tests.push_back(t);
  }
  run.tests[0].name = std::string(64, 'a');
  run.tests[1].name = "_1+2-3.4";
  run.tests[2].series.add_column("9lives", "\xc2\xb5m");  // µm
  run.tests[2].series.add_column("rate", "kg/(m^3 s) [SI], \"x\"");
  run.tests[2].series.append_row({1.0, 2.0});
  run.tests[2].snapshots.push_back(testing::make_snapshot("S.1", 3, 1));
  run.tests[3].start_state = "S.1";
  const std::string path = file("edges.h5");
  write_run(run, path);
  RunRecord back;
  ASSERT_NO_THROW(back = read_run(path));
  testing::expect_same(run, back);
}

// ---- the memory budget ----

// Values of all numeric datasets of a record: the columns and ten arrays per snapshot.
std::uint64_t values_of(const RunRecord& run) {
  std::uint64_t n = 0;
  auto add = [&n](const TestRecord& t) {
    n += t.series.rows() * t.series.columns().size();
    for (const Snapshot& s : t.snapshots) n += 10 * s.x.size();
  };
  for (const TestRecord& t : run.tests) add(t);
  if (run.checkpoint) add(*run.checkpoint);
  return n;
}

TEST_F(HostileFiles, FileClaimingMoreThanTheBudgetIsRefused) {
  const std::string path = file("run.h5");
  write_run(make_run(true), path);
  const std::uint64_t bytes = 8 * values_of(make_run(true));
  EXPECT_EQ(refusal(path, ReadOptions{.max_bytes = bytes - 1}),
            path + ": the datasets claim " + common::format_bytes(bytes) +
                " (largest /tests/iso/series/C_star, 3000 values), more than the memory budget "
                "of " +
                common::format_bytes(bytes - 1) + " (--max-memory)");
  EXPECT_NO_THROW(static_cast<void>(read_run(path, ReadOptions{.max_bytes = bytes})));
}

// A small file of well-compressed columns (all chunks there, so no storage check applies) that
// claims far more than it holds.
TEST_F(HostileFiles, CompressedFileClaimingMoreThanTheBudgetIsRefused) {
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    const hsize_t chunk = 1 << 16;
    ASSERT_GE(H5Pset_chunk(dcpl, 1, &chunk), 0);
    ASSERT_GE(H5Pset_deflate(dcpl, 1), 0);
    const hsize_t n = hsize_t{1} << 22;
    const std::vector<double> zeros(n, 0.0);
    for (const char* c : {"/tests/uni/series/time", "/tests/uni/series/nu",
                          "/tests/uni/series/p_star", "/tests/uni/series/eps_zz"}) {
      put_column(f, c, n, dcpl, 0);
      const hid_t d = H5Dopen2(f, c, H5P_DEFAULT);
      ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data()), 0);
      H5Dclose(d);
    }
    H5Pclose(dcpl);
  });
  EXPECT_LT(fs::file_size(path), 2U << 20);
  const std::string msg = refusal(path, ReadOptions{.max_bytes = 100'000'000});
  EXPECT_EQ(msg.rfind(path + ": the datasets claim 135 MB (largest /tests/uni/series/eps_zz, "
                             "4194304 values), more than the memory budget of 100 MB "
                             "(--max-memory)",
                      0),
            0U)
      << msg;
}

TEST(MemoryBudget, DefaultIsHalfTheAvailableMemoryAndAtLeastOneGiB) {
  constexpr std::uint64_t kGiB = std::uint64_t{1} << 30;
  const std::uint64_t budget = default_max_memory();
  const std::optional<std::uint64_t> available = common::available_memory();
  EXPECT_GE(budget, kGiB);
  // Other processes change the available memory between the two readings: within 20 %.
  if (available && *available / 2 > kGiB) {
    EXPECT_GT(budget, *available / 2 / 10 * 8);
    EXPECT_LT(budget, *available / 2 / 10 * 12);
  }
  if (!available) {
    EXPECT_EQ(budget, 4 * kGiB);
  }
  const std::uint64_t by_default = ReadOptions{}.max_bytes;
  EXPECT_GT(by_default, budget / 10 * 8);
  EXPECT_LT(by_default, budget / 10 * 12);
}

// ---- what is still read ----

// Chunked, shuffled, deflated and checksummed columns (h5py's gzip, demcal pack), here a constant
// one, which deflate shrinks the most; compact storage; an empty contiguous column without storage.
TEST_F(HostileFiles, CompressedCompactAndEmptyColumnsAreRead) {
  const std::string path = edited([](hid_t f) {
    const hid_t dcpl = new_dcpl();
    const hsize_t chunk = 1 << 16;
    ASSERT_GE(H5Pset_chunk(dcpl, 1, &chunk), 0);
    ASSERT_GE(H5Pset_fletcher32(dcpl), 0);
    ASSERT_GE(H5Pset_shuffle(dcpl), 0);
    ASSERT_GE(H5Pset_deflate(dcpl, 9), 0);
    put_column(f, "/tests/a.custom.test/series/zeros", 1 << 20, dcpl, 0);
    H5Pclose(dcpl);
    const hid_t d = H5Dopen2(f, "/tests/a.custom.test/series/zeros", H5P_DEFAULT);
    const std::vector<double> zeros(1 << 20, 0.0);
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, zeros.data()), 0);
    H5Dclose(d);
    const hid_t g = H5Gopen2(f, "/tests/a.custom.test/series", H5P_DEFAULT);
    const hid_t str = H5Tcopy(H5T_C_S1);
    H5Tset_size(str, H5T_VARIABLE);
    const hsize_t one = 1;
    const hid_t space = H5Screate_simple(1, &one, nullptr);
    const hid_t a = H5Acreate2(g, "columns", str, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* name = "zeros";
    H5Awrite(a, str, &name);
    H5Aclose(a);
    H5Sclose(space);
    H5Tclose(str);
    H5Gclose(g);

    const hid_t compact = new_dcpl();
    ASSERT_GE(H5Pset_layout(compact, H5D_COMPACT), 0);
    put_column(f, "/tests/uni/series/nu", 5, compact, 5);
    H5Pclose(compact);
    const hid_t late = new_dcpl();
    ASSERT_GE(H5Pset_alloc_time(late, H5D_ALLOC_TIME_LATE), 0);
    put_column(f, "/tests/d2_nu0.700/series/s", 0, late, 0);
    H5Pclose(late);
  });
  RunRecord run;
  ASSERT_NO_THROW(run = read_run(path));
  const std::vector<double>& z = run.tests[3].series.at("zeros").values;
  ASSERT_EQ(z.size(), 1U << 20);
  EXPECT_EQ(std::count(z.begin(), z.end(), 0.0), 1 << 20);
  EXPECT_EQ(run.tests[0].series.at("nu").values, (std::vector<double>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(run.tests[2].series.at("s").values.empty());
}

// demcal pack's files: chunked, shuffled and deflated columns and snapshot arrays.
TEST_F(HostileFiles, PackedFileIsRead) {
  const std::string path = file("packed.h5");
  write_run(make_run(true), path, WriteOptions{.compress = true});
  RunRecord run;
  ASSERT_NO_THROW(run = read_run(path));
  testing::expect_same(make_run(true), run);
}

}  // namespace
}  // namespace demcal::records
