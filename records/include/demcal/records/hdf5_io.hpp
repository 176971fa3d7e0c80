#pragma once
// The HDF5 reader and writer of run records. The layout (schema version kSchemaVersion) is
// documented in docs/data-format.md; another DEM code can write the same file with h5py.
//
// Both functions are safe to call from several threads (calls into HDF5 are serialised) and
// never print HDF5's error stack: every failure is a std::runtime_error with a one-line message
// that names the file and, where it applies, the HDF5 path of the offending object.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/common/printable.hpp"
#include "demcal/records/record.hpp"

namespace demcal::records {

// A records file that cannot be read: missing, unreadable, not HDF5, another schema version, or
// not the layout of docs/data-format.md. what() is one line naming the file and, where it
// applies, the HDF5 path of the offending object.
class ReadError : public std::runtime_error {
 public:
  // Control characters of untrusted parts are shown as \xNN, so the message stays one line.
  explicit ReadError(const std::string& what) : std::runtime_error(common::one_line(what)) {}
};

// Writes `run` to `path`, crash-safe: the file is written to `path + ".tmp"` in the same
// directory, closed, flushed to disk (fsync), and renamed over `path`, so a crash or kill
// leaves either the old file or the new one under `path`, never a truncated one. On error the
// temporary file is removed and an existing file at `path` is left untouched.
//
// Refuses (before creating any file) a record that the layout cannot hold or the reader would
// refuse: a test, snapshot, series column, start_state or checkpoint name that fails
// name_problem() (names.hpp; an empty start_state is fine); a mode that fails is_mode()
// (schema.hpp); a unit of more than 64 bytes or with a control character; duplicate test or
// snapshot names; snapshot arrays of unequal length; strings with a NUL character; a
// schema_version other than kSchemaVersion.
//
// An error of the system while writing (disk full, file too large, I/O error) is one line with
// the file and the system's reason: "cannot write records file RUN.h5: RUN.h5.tmp: No space
// left on device".
struct WriteOptions {
  // Chunked datasets with byte shuffle and deflate, for files written once to be shared
  // (`demcal pack`); readers need nothing special. Off for the run's own, often rewritten file.
  bool compress = false;
};
void write_run(const RunRecord& run, const std::string& path, const WriteOptions& options = {});

// The memory budget read_run() gives a file's values unless told otherwise, in bytes: half of
// the memory available now (common::available_memory(): MemAvailable, lowered to the room under
// the cgroup's memory.max), and at least 1 GiB; 4 GiB where that cannot be read. Read afresh at
// every call.
[[nodiscard]] std::uint64_t default_max_memory();

struct ReadOptions {
  // The most memory, in bytes, that the file's numeric datasets may claim, each value counted as
  // the 8-byte double it is read into. A file claiming more is refused before any value is read.
  std::uint64_t max_bytes = default_max_memory();
};

// Reads a run record and validates it: the file must exist and be HDF5, carry
// schema_version == kSchemaVersion, and hold every required group, attribute and dataset;
// the series columns of a test must have equal lengths, and so must a snapshot's arrays.
// NaN and Inf values are read as they are (the calibration decides what to do with them).
//
// The file is untrusted (records files are shared). Before reading any value the reader walks
// the whole file and refuses links other than hard links, objects linked twice, datasets that
// take their bytes from other files (external storage, virtual datasets), filters other than
// deflate, shuffle and fletcher32, numeric datasets whose stored bytes cannot hold the values
// they claim, and a file whose numeric datasets claim more than options.max_bytes. Names of
// tests, snapshots, columns, start states and the checkpoint must pass name_problem() (names.hpp),
// modes is_mode() (schema.hpp), units be at most 64 bytes without control characters
// (docs/data-format.md).
//
// Every failure, corrupt bytes included, is a ReadError. HDF5 itself can crash on a corrupt file
// (it does not check every heap reference it follows), so the file is first read in a forked child
// process, and read here only when the child read it without error.
[[nodiscard]] RunRecord read_run(const std::string& path, const ReadOptions& options = {});

// The same layout as an in-memory HDF5 file image, for sending a record between processes (the
// MPI ranks of `demcal simulate`): encode_run(r) decodes to a record equal to r, doubles bitwise.
// encode_run refuses what write_run refuses; decode_run throws ReadError ("<what>: ...") for
// bytes that are not such an image, and makes read_run's checks but for the memory budget (the
// image is in memory already). decode_run trusts its bytes as far as HDF5 does (no forked
// child): use it on images this code made, and read_run on files.
[[nodiscard]] std::vector<unsigned char> encode_run(const RunRecord& run);
[[nodiscard]] RunRecord decode_run(const std::vector<unsigned char>& image,
                                   const std::string& what);

}  // namespace demcal::records
