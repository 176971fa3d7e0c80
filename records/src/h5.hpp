#pragma once
// A small RAII layer over the HDF5 C API, private to the records module. Every hid_t the module
// opens lives in a Handle that closes it with the matching H5*close; every helper checks the
// return code and throws std::runtime_error with a one-line message naming the HDF5 path.
// The HDF5 error stack is never printed (silence_errors()); its innermost message is appended
// to exceptions as "(HDF5: ...)" where it helps.
#include <hdf5.h>

#include <array>
#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "demcal/common/printable.hpp"

namespace demcal::records::h5 {

// Owns one identifier; Close is the matching H5*close. Move-only.
template <herr_t (*Close)(hid_t)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }

  [[nodiscard]] hid_t get() const { return id_; }
  [[nodiscard]] bool valid() const { return id_ >= 0; }
  explicit operator bool() const { return valid(); }

  // Closes now and reports the result (a file's close is where its data reach the disk).
  herr_t close() {
    const herr_t r = valid() ? Close(id_) : 0;
    id_ = H5I_INVALID_HID;
    return r;
  }
  // Closes, ignoring errors (destructor and unwinding paths).
  void reset() {
    if (valid()) {
      static_cast<void>(Close(id_));
    }
    id_ = H5I_INVALID_HID;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

using File = Handle<H5Fclose>;
using Group = Handle<H5Gclose>;
using Dataset = Handle<H5Dclose>;
using Attribute = Handle<H5Aclose>;
using Space = Handle<H5Sclose>;
using Type = Handle<H5Tclose>;
using Plist = Handle<H5Pclose>;
using Object = Handle<H5Oclose>;

// HDF5 (as built by Debian) is not thread-safe: the module serialises its calls on this lock.
std::mutex& library_mutex();

// Turns off HDF5's automatic printing of error stacks for the calling thread.
void silence_errors();

// The innermost message on HDF5's error stack ("" when empty); clears the stack.
std::string reason();

// A failure of the operating system under HDF5 (a read or write of the file driver: disk full,
// file too large, I/O error). what() is "<what>: <strerror text>"; system_error() is the
// strerror text alone, for callers that name the file themselves.
class IoError : public std::runtime_error {
 public:
  IoError(const std::string& what, std::string system_error)
      : std::runtime_error(what + ": " + system_error), system_error_(std::move(system_error)) {}
  [[nodiscard]] const std::string& system_error() const { return system_error_; }

 private:
  std::string system_error_;
};

// Throws IoError(what, strerror(errno)) when HDF5's error stack holds the errno of a failed
// system call (its file drivers report "errno = N, error message = '...'", among internals such
// as byte counts that mean nothing to a user); else std::runtime_error(what + " (HDF5: " +
// reason() + ")"), or just `what` when the stack is empty. Clears the stack.
[[noreturn]] void fail(const std::string& what);

// An open object and its HDF5 path, for messages only. Names read from a file are untrusted
// text: child() quotes them with common::printable(), so a path never holds a control character
// or runs on for pages.
struct Loc {
  hid_t id;
  std::string path;
  [[nodiscard]] std::string child(const std::string& name) const {
    const std::string quoted = common::printable(name);
    return path == "/" ? "/" + quoted : path + "/" + quoted;
  }
};

// ---- writing ----

// A new group; `ordered` tracks link creation order, so that h5py and h5dump
// (--sort_by=creation_order) list the members in the order they were written.
Group create_group(const Loc& parent, const std::string& name, bool ordered);

void write_attr(const Loc& obj, const std::string& name, double value);
void write_attr(const Loc& obj, const std::string& name, const std::array<double, 3>& value);
void write_attr_int32(const Loc& obj, const std::string& name, std::int32_t value);
void write_attr_int64(const Loc& obj, const std::string& name, std::int64_t value);
void write_attr_uint64(const Loc& obj, const std::string& name, std::uint64_t value);
// Variable-length UTF-8 string, scalar.
void write_attr(const Loc& obj, const std::string& name, const std::string& value);
// 1-D array of variable-length UTF-8 strings; `values` must not be empty.
void write_attr(const Loc& obj, const std::string& name, const std::vector<std::string>& values);

// 1-D little-endian double dataset: contiguous, or chunked with shuffle and deflate (compress).
Dataset write_doubles(const Loc& parent, const std::string& name, const std::vector<double>& v,
                      bool compress = false);

// ---- reading ----

bool has_link(const Loc& parent, const std::string& name);
bool has_attr(const Loc& obj, const std::string& name);
// Link names of a group, in name order.
std::vector<std::string> link_names(const Loc& group);
// Attribute names of an object, in name order.
std::vector<std::string> attr_names(const Loc& obj);

// Opens a group; "missing group P" or "P is not a group".
Group open_group(const Loc& parent, const std::string& name);

double read_attr_double(const Loc& obj, const std::string& name);
std::array<double, 3> read_attr_double3(const Loc& obj, const std::string& name);
std::int64_t read_attr_int64(const Loc& obj, const std::string& name);
std::uint64_t read_attr_uint64(const Loc& obj, const std::string& name);
// 0 or 1, stored as an integer or as h5py's boolean enum.
bool read_attr_bool(const Loc& obj, const std::string& name);
// A scalar string attribute, variable- or fixed-length.
std::string read_attr_string(const Loc& obj, const std::string& name);
// A 1-D array of strings (a scalar string counts as one element).
std::vector<std::string> read_attr_strings(const Loc& obj, const std::string& name);

// ---- what a file may contain (the reader's first pass) ----

// The numeric datasets a file claims, for the memory budget: their values in total and the
// largest one. Reading converts every value to a double (8 bytes).
struct TreeSummary {
  std::uint64_t values = 0;
  std::uint64_t largest_values = 0;
  std::string largest_path;
};

// Walks every group reachable from the root and refuses, before any value is read, what a records
// file from someone else could use against the reader: a link that is not a hard link (soft,
// external, user-defined), an object linked twice (a cycle, or one dataset read many times),
// groups nested deeper than kMaxDepth, datasets with external storage or a virtual layout (both
// read other files), filters other than deflate, shuffle and fletcher32, numeric types of
// unusual size, and numeric datasets whose stored bytes cannot hold the values they claim
// (unallocated storage, missing chunks: HDF5 reads them as fill values). `file_size` is the size
// of the file in bytes. Throws std::runtime_error naming the HDF5 path.
inline constexpr int kMaxDepth = 32;
// Deflate expands at most about 1032:1 (zlib's limit); claimed bytes beyond that from the stored
// bytes, plus this slack per dataset for headers and edge chunks, cannot be real data.
inline constexpr std::uint64_t kDeflateMaxRatio = 1032;
inline constexpr std::uint64_t kChunkSlackBytes = 1 << 16;
TreeSummary check_tree(hid_t file, std::uint64_t file_size);

// A 1-D numeric dataset converted to double; "missing dataset P" when absent.
std::vector<double> read_doubles(const Loc& parent, const std::string& name);
// Opens a dataset (to read its attributes); "missing dataset P" or "P is not a dataset".
Dataset open_dataset(const Loc& parent, const std::string& name);

}  // namespace demcal::records::h5
