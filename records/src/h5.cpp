// The RAII layer over the HDF5 C API: attribute and dataset helpers with checked return codes.
#include "h5.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <map>
#include <optional>
#include <stdexcept>

namespace demcal::records::h5 {

namespace {

// What an error stack says: its innermost message, and the errno of a failed system call if a
// file driver reported one ("..., errno = 28, error message = 'No space left on device', ...").
struct StackReport {
  std::string innermost;
  int error_number = 0;
};

herr_t scan_error(unsigned n, const H5E_error2_t* err, void* data) {
  if (err == nullptr || err->desc == nullptr) {
    return 0;
  }
  auto* report = static_cast<StackReport*>(data);
  if (n == 0) {
    report->innermost = err->desc;
  }
  if (report->error_number == 0) {
    const char* at = std::strstr(err->desc, "errno = ");
    if (at != nullptr) {
      report->error_number = std::atoi(at + std::strlen("errno = "));
    }
  }
  return 0;
}

StackReport scan_stack() {
  StackReport r;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, scan_error, &r);
  H5Eclear2(H5E_DEFAULT);
  return r;
}

herr_t collect_attr_name(hid_t /*loc*/, const char* name, const H5A_info_t* /*info*/, void* data) {
  try {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  } catch (...) {
    return -1;
  }
}

// Variable-length UTF-8 string type (file and memory alike).
Type vlen_string_type(H5T_cset_t cset = H5T_CSET_UTF8) {
  Type t(H5Tcopy(H5T_C_S1));
  if (!t || H5Tset_size(t.get(), H5T_VARIABLE) < 0 || H5Tset_cset(t.get(), cset) < 0) {
    fail("cannot make a string type");
  }
  return t;
}

Attribute create_attr(const Loc& obj, const std::string& name, hid_t file_type, hid_t space) {
  Attribute a(H5Acreate2(obj.id, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT));
  if (!a) {
    fail("cannot create attribute '" + name + "' of " + obj.path);
  }
  return a;
}

Space scalar_space() {
  Space s(H5Screate(H5S_SCALAR));
  if (!s) {
    fail("cannot make a scalar dataspace");
  }
  return s;
}

Space vector_space(hsize_t n) {
  Space s(H5Screate_simple(1, &n, nullptr));
  if (!s) {
    fail("cannot make a dataspace of " + std::to_string(n) + " elements");
  }
  return s;
}

template <class T>
void write_scalar(const Loc& obj, const std::string& name, hid_t file_type, hid_t mem_type,
                  const T& value) {
  const Space space = scalar_space();
  const Attribute a = create_attr(obj, name, file_type, space.get());
  if (H5Awrite(a.get(), mem_type, &value) < 0) {
    fail("cannot write attribute '" + name + "' of " + obj.path);
  }
}

std::string attr_where(const Loc& obj, const std::string& name) {
  return "attribute '" + common::printable(name) + "' of " + obj.path;
}

Attribute open_attr(const Loc& obj, const std::string& name) {
  if (!has_attr(obj, name)) {
    fail("missing " + attr_where(obj, name));
  }
  Attribute a(H5Aopen(obj.id, name.c_str(), H5P_DEFAULT));
  if (!a) {
    fail("cannot open " + attr_where(obj, name));
  }
  return a;
}

// Number of elements of an attribute, with its type class.
struct AttrShape {
  Type type;
  H5T_class_t cls;
  hssize_t points;
};

AttrShape shape_of(const Attribute& a, const Loc& obj, const std::string& name) {
  Type t(H5Aget_type(a.get()));
  const Space s(H5Aget_space(a.get()));
  if (!t || !s) {
    fail("cannot inspect " + attr_where(obj, name));
  }
  const H5T_class_t cls = H5Tget_class(t.get());
  const hssize_t n = H5Sget_simple_extent_npoints(s.get());
  const int rank = H5Sget_simple_extent_ndims(s.get());
  if (n < 0 || rank < 0 || rank > 1) {
    fail(attr_where(obj, name) + " must be a scalar or a 1-D array");
  }
  return AttrShape{std::move(t), cls, n};
}

// Reads `count` numbers of an integer or floating-point attribute as `mem_type`.
template <class T>
std::vector<T> read_numbers(const Loc& obj, const std::string& name, hid_t mem_type, hssize_t count,
                            bool integer_only) {
  const Attribute a = open_attr(obj, name);
  const AttrShape sh = shape_of(a, obj, name);
  const bool ok = sh.cls == H5T_INTEGER || (!integer_only && sh.cls == H5T_FLOAT);
  if (!ok) {
    fail(attr_where(obj, name) + (integer_only ? " must be an integer" : " must be a number"));
  }
  if (sh.points != count) {
    fail(attr_where(obj, name) + " has " + std::to_string(sh.points) + " elements, expected " +
         std::to_string(count));
  }
  std::vector<T> v(static_cast<std::size_t>(count));
  if (H5Aread(a.get(), mem_type, v.data()) < 0) {
    fail("cannot read " + attr_where(obj, name));
  }
  return v;
}

// The value of a native integer of `size` bytes at `p`.
std::int64_t native_integer(const unsigned char* p, std::size_t size, bool is_signed) {
  switch (size) {
    case 1: {
      std::int8_t s = 0;
      std::uint8_t u = 0;
      std::memcpy(&s, p, 1);
      std::memcpy(&u, p, 1);
      return is_signed ? s : u;
    }
    case 2: {
      std::int16_t s = 0;
      std::uint16_t u = 0;
      std::memcpy(&s, p, 2);
      std::memcpy(&u, p, 2);
      return is_signed ? s : u;
    }
    case 4: {
      std::int32_t s = 0;
      std::uint32_t u = 0;
      std::memcpy(&s, p, 4);
      std::memcpy(&u, p, 4);
      return is_signed ? std::int64_t{s} : std::int64_t{u};
    }
    default: {
      std::int64_t s = 0;
      std::memcpy(&s, p, 8);
      return s;
    }
  }
}

}  // namespace

std::mutex& library_mutex() {
  static std::mutex m;
  return m;
}

void silence_errors() {
  // In a thread-safe build of HDF5 (Debian's is) each thread has its own error stack and its own
  // automatic printing, so every thread that calls into the library turns it off once.
  thread_local bool silenced = false;
  if (!silenced) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    silenced = true;
  }
}

std::string reason() {
  return scan_stack().innermost;
}

void fail(const std::string& what) {
  const StackReport r = scan_stack();
  if (r.error_number > 0) {
    throw IoError(what, std::strerror(r.error_number));
  }
  throw std::runtime_error(r.innermost.empty() ? what : what + " (HDF5: " + r.innermost + ")");
}

// ---- writing ----

Group create_group(const Loc& parent, const std::string& name, bool ordered) {
  Plist gcpl(H5Pcreate(H5P_GROUP_CREATE));
  if (!gcpl) {
    fail("cannot make group properties");
  }
  if (ordered &&
      H5Pset_link_creation_order(gcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED) < 0) {
    fail("cannot track creation order");
  }
  Group g(H5Gcreate2(parent.id, name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT));
  if (!g) {
    fail("cannot create group " + parent.child(name));
  }
  return g;
}

void write_attr(const Loc& obj, const std::string& name, double value) {
  write_scalar(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, value);
}

void write_attr(const Loc& obj, const std::string& name, const std::array<double, 3>& value) {
  const Space space = vector_space(3);
  const Attribute a = create_attr(obj, name, H5T_IEEE_F64LE, space.get());
  if (H5Awrite(a.get(), H5T_NATIVE_DOUBLE, value.data()) < 0) {
    fail("cannot write " + attr_where(obj, name));
  }
}

void write_attr_int32(const Loc& obj, const std::string& name, std::int32_t value) {
  write_scalar(obj, name, H5T_STD_I32LE, H5T_NATIVE_INT32, value);
}

void write_attr_int64(const Loc& obj, const std::string& name, std::int64_t value) {
  write_scalar(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, value);
}

void write_attr_uint64(const Loc& obj, const std::string& name, std::uint64_t value) {
  write_scalar(obj, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, value);
}

void write_attr(const Loc& obj, const std::string& name, const std::string& value) {
  const Type t = vlen_string_type();
  const char* p = value.c_str();
  write_scalar(obj, name, t.get(), t.get(), p);
}

void write_attr(const Loc& obj, const std::string& name, const std::vector<std::string>& values) {
  const Type t = vlen_string_type();
  const Space space = vector_space(values.size());
  const Attribute a = create_attr(obj, name, t.get(), space.get());
  std::vector<const char*> p;
  p.reserve(values.size());
  for (const std::string& s : values) {
    p.push_back(s.c_str());
  }
  if (H5Awrite(a.get(), t.get(), p.data()) < 0) {
    fail("cannot write " + attr_where(obj, name));
  }
}

Dataset write_doubles(const Loc& parent, const std::string& name, const std::vector<double>& v,
                      bool compress) {
  const std::string where = parent.child(name);
  const hsize_t n = v.size();
  const Space space = vector_space(n);
  // By default contiguous and uncompressed: shuffle + deflate saves only 10-30 % on DEM data
  // (mantissas are noise) and makes writing ten times slower, while the file is rewritten at every
  // checkpoint. Compressed (one chunk of up to 2^16 values, byte shuffle, deflate level 6) for
  // files written once to be shared; short columns gain nothing and stay contiguous.
  Plist dcpl(H5Pcreate(H5P_DATASET_CREATE));
  if (!dcpl) {
    fail("cannot make dataset properties for " + where);
  }
  if (compress && n >= 256) {
    const hsize_t chunk = std::min<hsize_t>(n, hsize_t{1} << 16);
    if (H5Pset_chunk(dcpl.get(), 1, &chunk) < 0 || H5Pset_shuffle(dcpl.get()) < 0 ||
        H5Pset_deflate(dcpl.get(), 6) < 0) {
      fail("cannot set compression for " + where);
    }
  }
  Dataset d(H5Dcreate2(parent.id, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                       dcpl.get(), H5P_DEFAULT));
  if (!d) {
    fail("cannot create dataset " + where);
  }
  if (n > 0 && H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    fail("cannot write dataset " + where);
  }
  return d;
}

// ---- reading ----

bool has_link(const Loc& parent, const std::string& name) {
  const htri_t r = H5Lexists(parent.id, name.c_str(), H5P_DEFAULT);
  if (r < 0) {
    fail("cannot look up " + parent.child(name));
  }
  return r > 0;
}

bool has_attr(const Loc& obj, const std::string& name) {
  const htri_t r = H5Aexists(obj.id, name.c_str());
  if (r < 0) {
    fail("cannot look up " + attr_where(obj, name));
  }
  return r > 0;
}

std::vector<std::string> link_names(const Loc& group) {
  H5G_info_t info;
  if (H5Gget_info(group.id, &info) < 0) {
    fail("cannot list the members of " + group.path);
  }
  std::vector<std::string> names;
  names.reserve(info.nlinks);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    const ssize_t len =
        H5Lget_name_by_idx(group.id, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
    if (len < 0) {
      fail("cannot list the members of " + group.path);
    }
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    if (H5Lget_name_by_idx(group.id, ".", H5_INDEX_NAME, H5_ITER_INC, i, name.data(), name.size(),
                           H5P_DEFAULT) < 0) {
      fail("cannot list the members of " + group.path);
    }
    name.resize(static_cast<std::size_t>(len));
    names.push_back(std::move(name));
  }
  return names;
}

std::vector<std::string> attr_names(const Loc& obj) {
  std::vector<std::string> names;
  hsize_t idx = 0;
  if (H5Aiterate2(obj.id, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_attr_name, &names) < 0) {
    fail("cannot list the attributes of " + obj.path);
  }
  return names;
}

Group open_group(const Loc& parent, const std::string& name) {
  const std::string where = parent.child(name);
  if (!has_link(parent, name)) {
    fail("missing group " + where);
  }
  Group g(H5Gopen2(parent.id, name.c_str(), H5P_DEFAULT));
  if (!g) {
    fail(where + " is not a group");
  }
  return g;
}

Dataset open_dataset(const Loc& parent, const std::string& name) {
  const std::string where = parent.child(name);
  if (!has_link(parent, name)) {
    fail("missing dataset " + where);
  }
  Dataset d(H5Dopen2(parent.id, name.c_str(), H5P_DEFAULT));
  if (!d) {
    fail(where + " is not a dataset");
  }
  return d;
}

double read_attr_double(const Loc& obj, const std::string& name) {
  return read_numbers<double>(obj, name, H5T_NATIVE_DOUBLE, 1, false).front();
}

std::array<double, 3> read_attr_double3(const Loc& obj, const std::string& name) {
  const std::vector<double> v = read_numbers<double>(obj, name, H5T_NATIVE_DOUBLE, 3, false);
  return {v[0], v[1], v[2]};
}

std::int64_t read_attr_int64(const Loc& obj, const std::string& name) {
  {
    const Attribute a = open_attr(obj, name);
    const AttrShape sh = shape_of(a, obj, name);
    if (sh.cls == H5T_INTEGER && H5Tget_sign(sh.type.get()) == H5T_SGN_NONE &&
        H5Tget_size(sh.type.get()) >= 8) {
      std::uint64_t u = 0;
      if (sh.points != 1 || H5Aread(a.get(), H5T_NATIVE_UINT64, &u) < 0) {
        fail("cannot read " + attr_where(obj, name));
      }
      if (u > static_cast<std::uint64_t>(INT64_MAX)) {
        fail(attr_where(obj, name) + " is out of range: " + std::to_string(u));
      }
      return static_cast<std::int64_t>(u);
    }
  }
  return read_numbers<std::int64_t>(obj, name, H5T_NATIVE_INT64, 1, true).front();
}

std::uint64_t read_attr_uint64(const Loc& obj, const std::string& name) {
  {
    const Attribute a = open_attr(obj, name);
    const AttrShape sh = shape_of(a, obj, name);
    if (sh.cls == H5T_INTEGER && H5Tget_sign(sh.type.get()) != H5T_SGN_NONE) {
      std::int64_t s = 0;
      if (sh.points != 1 || H5Aread(a.get(), H5T_NATIVE_INT64, &s) < 0) {
        fail("cannot read " + attr_where(obj, name));
      }
      if (s < 0) {
        fail(attr_where(obj, name) + " is negative: " + std::to_string(s));
      }
      return static_cast<std::uint64_t>(s);
    }
  }
  return read_numbers<std::uint64_t>(obj, name, H5T_NATIVE_UINT64, 1, true).front();
}

bool read_attr_bool(const Loc& obj, const std::string& name) {
  std::optional<std::int64_t> v;
  {
    const Attribute a = open_attr(obj, name);
    const AttrShape sh = shape_of(a, obj, name);
    if (sh.cls == H5T_ENUM) {
      // h5py stores numpy booleans as an enum over int8 (FALSE = 0, TRUE = 1).
      const Type native(H5Tget_native_type(sh.type.get(), H5T_DIR_ASCEND));
      const std::size_t size = native ? H5Tget_size(native.get()) : 0;
      if (sh.points != 1 || (size != 1 && size != 2 && size != 4 && size != 8)) {
        fail("cannot read " + attr_where(obj, name));
      }
      std::array<unsigned char, 8> raw{};
      if (H5Aread(a.get(), native.get(), raw.data()) < 0) {
        fail("cannot read " + attr_where(obj, name));
      }
      v = native_integer(raw.data(), size, H5Tget_sign(native.get()) != H5T_SGN_NONE);
    }
  }
  if (!v) {
    v = read_numbers<std::int64_t>(obj, name, H5T_NATIVE_INT64, 1, true).front();
  }
  if (*v != 0 && *v != 1) {
    fail(attr_where(obj, name) + " must be 0 or 1, found " + std::to_string(*v));
  }
  return *v == 1;
}

std::vector<std::string> read_attr_strings(const Loc& obj, const std::string& name) {
  const Attribute a = open_attr(obj, name);
  const AttrShape sh = shape_of(a, obj, name);
  if (sh.cls != H5T_STRING) {
    fail(attr_where(obj, name) + " must be a string");
  }
  const auto n = static_cast<std::size_t>(sh.points);
  const H5T_cset_t cset = H5Tget_cset(sh.type.get());
  std::vector<std::string> out;
  out.reserve(n);
  const htri_t variable = H5Tis_variable_str(sh.type.get());
  if (variable < 0) {
    fail("cannot inspect " + attr_where(obj, name));
  }
  if (variable > 0) {
    const Type mem = vlen_string_type(cset);
    std::vector<char*> p(n, nullptr);
    if (n > 0 && H5Aread(a.get(), mem.get(), p.data()) < 0) {
      fail("cannot read " + attr_where(obj, name));
    }
    for (char* s : p) {
      out.emplace_back(s != nullptr ? s : "");
      H5free_memory(s);
    }
    return out;
  }
  const std::size_t size = H5Tget_size(sh.type.get());
  const H5T_str_t pad = H5Tget_strpad(sh.type.get());
  if (size == 0) {
    fail("cannot inspect " + attr_where(obj, name));
  }
  Type mem(H5Tcopy(H5T_C_S1));
  if (!mem || H5Tset_size(mem.get(), size) < 0 || H5Tset_cset(mem.get(), cset) < 0 ||
      H5Tset_strpad(mem.get(), pad) < 0) {
    fail("cannot make a string type");
  }
  std::vector<char> buf(n * size);
  if (n > 0 && H5Aread(a.get(), mem.get(), buf.data()) < 0) {
    fail("cannot read " + attr_where(obj, name));
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::string s(buf.data() + i * size, size);
    if (pad == H5T_STR_SPACEPAD) {
      s.erase(s.find_last_not_of(' ') + 1);
    } else {
      s.resize(std::min(s.size(), s.find('\0')));
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::string read_attr_string(const Loc& obj, const std::string& name) {
  std::vector<std::string> v = read_attr_strings(obj, name);
  if (v.size() != 1) {
    fail(attr_where(obj, name) + " must be a single string, found " + std::to_string(v.size()));
  }
  return std::move(v.front());
}

// ---- what a file may contain ----

namespace {

// File names and link targets quoted in messages are cut after this many bytes.
constexpr std::size_t kMaxFileName = 1024;

struct LinkEntry {
  std::string name;
  H5L_type_t type;
  haddr_t address;  // of the object, for hard links
};

herr_t collect_link(hid_t /*group*/, const char* name, const H5L_info_t* info, void* data) {
  try {
    static_cast<std::vector<LinkEntry>*>(data)->push_back(
        {name, info->type, info->type == H5L_TYPE_HARD ? info->u.address : HADDR_UNDEF});
    return 0;
  } catch (...) {
    return -1;
  }
}

// "a soft link to /x", "an external link to other.h5:/x", "a user-defined link (type 99)".
std::string describe_link(hid_t group, const LinkEntry& link) {
  std::string target;
  H5L_info_t info;
  if (H5Lget_info(group, link.name.c_str(), &info, H5P_DEFAULT) >= 0 && info.u.val_size > 0 &&
      info.u.val_size <= 4096) {
    std::vector<char> value(info.u.val_size);
    if (H5Lget_val(group, link.name.c_str(), value.data(), value.size(), H5P_DEFAULT) >= 0) {
      if (link.type == H5L_TYPE_SOFT) {
        target = std::string(value.data(), strnlen(value.data(), value.size()));
      } else if (link.type == H5L_TYPE_EXTERNAL) {
        unsigned flags = 0;
        const char* file = nullptr;
        const char* object = nullptr;
        if (H5Lunpack_elink_val(value.data(), value.size(), &flags, &file, &object) >= 0 &&
            file != nullptr && object != nullptr) {
          target = std::string(file) + ":" + object;
        }
      }
    }
  }
  H5Eclear2(H5E_DEFAULT);
  const std::string to = target.empty() ? "" : " to " + common::printable(target, kMaxFileName);
  switch (link.type) {
    case H5L_TYPE_SOFT:
      return "a soft link" + to;
    case H5L_TYPE_EXTERNAL:
      return "an external link" + to;
    default:
      return "a user-defined link (type " + std::to_string(static_cast<int>(link.type)) + ")";
  }
}

// a * b, or nullopt when it does not fit in 64 bits.
std::optional<std::uint64_t> times(std::uint64_t a, std::uint64_t b) {
  if (a != 0 && b > UINT64_MAX / a) {
    return std::nullopt;
  }
  return a * b;
}

class TreeCheck {
 public:
  TreeCheck(hid_t file, std::uint64_t file_size) : file_size_(file_size) {
    // A userblock before the superblock shifts every address: the data must end before the file.
    const Plist fcpl(H5Fget_create_plist(file));
    hsize_t userblock = 0;
    if (!fcpl || H5Pget_userblock(fcpl.get(), &userblock) < 0) {
      fail("cannot inspect the file's creation properties");
    }
    room_ = userblock < file_size ? file_size - userblock : 0;
    H5O_info_t info;
    if (H5Oget_info2(file, &info, H5O_INFO_BASIC) < 0) {
      fail("cannot inspect the root group");
    }
    seen_.emplace(info.addr, "/");
  }

  void group(const Loc& g, int depth) {
    if (depth > kMaxDepth) {
      fail(g.path + " is nested more than " + std::to_string(kMaxDepth) + " groups deep");
    }
    std::vector<LinkEntry> links;
    hsize_t idx = 0;
    if (H5Literate(g.id, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_link, &links) < 0) {
      fail("cannot list the members of " + g.path);
    }
    for (const LinkEntry& link : links) {
      const std::string where = g.child(link.name);
      // HDF5 takes a name with '/' as a path, whose links it would follow.
      if (link.name.empty() || link.name == "." || link.name.find('/') != std::string::npos) {
        fail(g.path + " has a member named '" + common::printable(link.name) + "' (corrupt file?)");
      }
      // The schema uses hard links only; any other kind is followed by HDF5 when opened, to
      // another place in the file or to another file.
      if (link.type != H5L_TYPE_HARD) {
        fail(where + " is " + describe_link(g.id, link) + "; records files use hard links only");
      }
      const auto [first, fresh] = seen_.emplace(link.address, where);
      if (!fresh) {
        fail(where + " links to the object already linked as " + first->second +
             "; records files link every object once");
      }
      const Object o(H5Oopen(g.id, link.name.c_str(), H5P_DEFAULT));
      if (!o) {
        fail("cannot open " + where);
      }
      switch (H5Iget_type(o.get())) {
        case H5I_GROUP:
          group(Loc{o.get(), where}, depth + 1);
          break;
        case H5I_DATASET:
          dataset(o.get(), where);
          break;
        default:  // a named datatype
          break;
      }
    }
  }

  [[nodiscard]] const TreeSummary& summary() const { return summary_; }

 private:
  // One dataset: its bytes inside the file (no external file, not virtual, known filters), a
  // type the reader takes, and for a numeric one storage that holds exactly the values its
  // dataspace claims; counted into the summary. Any other case fails naming the dataset.
  void dataset(hid_t d, const std::string& where) {
    const Plist dcpl(H5Dget_create_plist(d));
    if (!dcpl) {
      fail("cannot inspect dataset " + where);
    }
    refuse_outside_storage(dcpl.get(), where);
    check_filters(dcpl.get(), where);
    const H5D_layout_t layout = H5Pget_layout(dcpl.get());
    const Extent e = extent_of(d, where);
    if (!e.numeric) {
      // Never read (the reader refuses such a dataset where the schema needs numbers); only its
      // storage must lie inside the file.
      if (layout == H5D_CONTIGUOUS) {
        check_contiguous_inside(d, where);
      }
      return;
    }
    check_numeric_storage(d, dcpl.get(), layout, e, where);
    summary_.values =
        e.values > UINT64_MAX - summary_.values ? UINT64_MAX : summary_.values + e.values;
    if (e.values > summary_.largest_values || summary_.largest_path.empty()) {
      summary_.largest_values = e.values;
      summary_.largest_path = where;
    }
  }

  // External storage and virtual datasets take their bytes from other files: a records file
  // could copy any file the reader can read into the record, and on into reports.
  static void refuse_outside_storage(hid_t dcpl, const std::string& where) {
    const int external = H5Pget_external_count(dcpl);
    if (external < 0) {
      fail("cannot inspect dataset " + where);
    }
    if (external > 0) {
      std::vector<char> name(kMaxFileName + 1);
      off_t offset = 0;
      hsize_t size = 0;
      if (H5Pget_external(dcpl, 0, name.size() - 1, name.data(), &offset, &size) < 0) {
        name[0] = '\0';
      }
      fail("dataset " + where + " is stored in the external file '" +
           common::printable(name.data(), kMaxFileName) +
           "'; records files keep their data inside");
    }
    if (H5Pget_layout(dcpl) == H5D_VIRTUAL) {
      std::vector<char> name(kMaxFileName + 1);
      if (H5Pget_virtual_filename(dcpl, 0, name.data(), name.size()) < 0) {
        name[0] = '\0';
      }
      fail("dataset " + where + " is a virtual dataset (mapped from '" +
           common::printable(name.data(), kMaxFileName) +
           "'); records files keep their data inside");
    }
  }

  // What a dataset claims: numeric (float of 4 or 8 bytes, integer of 1 to 8) or not, its type
  // size, its dimensions and their product (0 for a null dataspace).
  struct Extent {
    bool numeric = false;
    std::size_t type_size = 0;
    std::vector<hsize_t> dims;
    std::uint64_t values = 0;
  };

  static Extent extent_of(hid_t d, const std::string& where) {
    const Type t(H5Dget_type(d));
    const Space space(H5Dget_space(d));
    if (!t || !space) {
      fail("cannot inspect dataset " + where);
    }
    Extent e;
    const H5T_class_t cls = H5Tget_class(t.get());
    e.type_size = H5Tget_size(t.get());
    e.numeric = cls == H5T_FLOAT || cls == H5T_INTEGER;
    if (cls == H5T_FLOAT && e.type_size != 4 && e.type_size != 8) {
      fail("dataset " + where + " has a floating-point type of " + std::to_string(e.type_size) +
           " bytes; the reader takes 4 or 8");
    }
    if (cls == H5T_INTEGER && (e.type_size == 0 || e.type_size > 8)) {
      fail("dataset " + where + " has an integer type of " + std::to_string(e.type_size) +
           " bytes; the reader takes 1 to 8");
    }
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > H5S_MAX_RANK) {
      fail("cannot inspect dataset " + where);
    }
    e.dims.resize(static_cast<std::size_t>(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), e.dims.data(), nullptr) < 0) {
      fail("cannot inspect dataset " + where);
    }
    e.values = H5Sget_simple_extent_type(space.get()) == H5S_NULL ? 0 : 1;
    for (const hsize_t n : e.dims) {
      const auto v = times(e.values, n);
      if (!v) {
        fail("dataset " + where + " claims more than 2^64 values (corrupt file?)");
      }
      e.values = *v;
    }
    return e;
  }

  // A numeric dataset's storage holds exactly values * type size bytes, allocated and inside the
  // file (compact, contiguous or chunked; another layout fails).
  void check_numeric_storage(hid_t d, hid_t dcpl, H5D_layout_t layout, const Extent& e,
                             const std::string& where) const {
    const auto bytes = times(e.values, e.type_size);
    if (!bytes) {
      fail("dataset " + where + " claims more than 2^64 bytes (corrupt file?)");
    }
    const std::string claims =
        "dataset " + where + " claims " + std::to_string(e.values) + " values";
    const auto check_stored = [&] {
      const hsize_t stored = H5Dget_storage_size(d);
      if (stored != *bytes) {
        fail(claims + " (" + std::to_string(*bytes) + " bytes) but stores " +
             std::to_string(stored));
      }
    };
    switch (layout) {
      case H5D_COMPACT:
        check_stored();
        break;
      case H5D_CONTIGUOUS: {
        if (e.values == 0) {
          break;  // may have no storage at all
        }
        H5D_space_status_t status{};
        if (H5Dget_space_status(d, &status) < 0) {
          fail("cannot inspect dataset " + where);
        }
        if (status != H5D_SPACE_STATUS_ALLOCATED) {
          fail(claims + " but has no storage in the file (it would read as fill values)");
        }
        check_stored();
        check_contiguous_inside(d, where);
        break;
      }
      case H5D_CHUNKED: {
        const Space space(H5Dget_space(d));
        if (!space) {
          fail("cannot inspect dataset " + where);
        }
        check_chunks(d, dcpl, space.get(), e.dims, *bytes, claims, where);
        break;
      }
      default:
        fail("dataset " + where + " has an unknown storage layout");
    }
  }

  // Filters HDF5 would otherwise look for as plugins on HDF5_PLUGIN_PATH (code from anywhere)
  // or decode with unknown expansion; demcal and h5py's gzip write only these three.
  static void check_filters(hid_t dcpl, const std::string& where) {
    const int n = H5Pget_nfilters(dcpl);
    if (n < 0) {
      fail("cannot inspect dataset " + where);
    }
    for (int i = 0; i < n; ++i) {
      unsigned flags = 0;
      std::size_t cd_count = 0;
      unsigned config = 0;
      std::array<char, 128> name{};
      const H5Z_filter_t id = H5Pget_filter2(dcpl, static_cast<unsigned>(i), &flags, &cd_count,
                                             nullptr, name.size(), name.data(), &config);
      if (id == H5Z_FILTER_DEFLATE || id == H5Z_FILTER_SHUFFLE || id == H5Z_FILTER_FLETCHER32) {
        continue;
      }
      fail("dataset " + where + " uses the HDF5 filter " + std::to_string(id) + " ('" +
           common::printable(name.data()) + "'); the reader takes deflate, shuffle and fletcher32");
    }
  }

  void check_contiguous_inside(hid_t d, const std::string& where) const {
    const hsize_t stored = H5Dget_storage_size(d);
    if (stored == 0) {
      return;
    }
    const haddr_t offset = H5Dget_offset(d);
    if (offset == HADDR_UNDEF || offset > room_ || stored > room_ - offset) {
      fail("dataset " + where + " has " + std::to_string(stored) + " bytes of storage at offset " +
           (offset == HADDR_UNDEF ? std::string("(none)") : std::to_string(offset)) +
           ", beyond the end of the " + std::to_string(file_size_) + "-byte file");
    }
  }

  void check_chunks(hid_t d, hid_t dcpl, hid_t space, const std::vector<hsize_t>& dims,
                    std::uint64_t bytes, const std::string& claims,
                    const std::string& where) const {
    if (bytes == 0) {
      return;
    }
    std::vector<hsize_t> chunk(dims.size());
    if (H5Pget_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data()) !=
        static_cast<int>(chunk.size())) {
      fail("cannot inspect the chunks of dataset " + where);
    }
    std::uint64_t expected = 1;
    for (std::size_t i = 0; i < dims.size(); ++i) {
      if (chunk[i] == 0) {
        fail("dataset " + where + " has a chunk dimension of 0 (corrupt file?)");
      }
      const auto e = times(expected, dims[i] / chunk[i] + (dims[i] % chunk[i] != 0 ? 1 : 0));
      if (!e) {
        fail(claims + " in more than 2^64 chunks (corrupt file?)");
      }
      expected = *e;
    }
    // The dataset's own dataspace, not H5S_ALL, which HDF5 1.10 mishandles here.
    hsize_t stored_chunks = 0;
    if (H5Dget_num_chunks(d, space, &stored_chunks) < 0) {
      fail("cannot count the chunks of dataset " + where);
    }
    if (stored_chunks != expected) {
      fail(claims + " in " + std::to_string(expected) + " chunks but stores " +
           std::to_string(stored_chunks) + " (missing chunks would read as fill values)");
    }
    const hsize_t stored = H5Dget_storage_size(d);
    if (stored > room_) {
      fail("dataset " + where + " claims " + std::to_string(stored) +
           " bytes of chunks, more than the " + std::to_string(file_size_) + "-byte file holds");
    }
    const auto most = times(stored, kDeflateMaxRatio);
    if (most && bytes > *most + kChunkSlackBytes) {
      fail(claims + " (" + std::to_string(bytes) + " bytes) from " + std::to_string(stored) +
           " stored bytes, more than deflate can expand");
    }
  }

  std::uint64_t file_size_;
  std::uint64_t room_ = 0;
  std::map<haddr_t, std::string> seen_;
  TreeSummary summary_;
};

}  // namespace

TreeSummary check_tree(hid_t file, std::uint64_t file_size) {
  TreeCheck check(file, file_size);
  check.group(Loc{file, "/"}, 0);
  return check.summary();
}

std::vector<double> read_doubles(const Loc& parent, const std::string& name) {
  const std::string where = parent.child(name);
  const Dataset d = open_dataset(parent, name);
  const Type t(H5Dget_type(d.get()));
  const Space s(H5Dget_space(d.get()));
  if (!t || !s) {
    fail("cannot inspect dataset " + where);
  }
  const H5T_class_t cls = H5Tget_class(t.get());
  if (cls != H5T_FLOAT && cls != H5T_INTEGER) {
    fail("dataset " + where + " must be numeric");
  }
  if (H5Sget_simple_extent_ndims(s.get()) != 1) {
    fail("dataset " + where + " must be 1-D");
  }
  hsize_t n = 0;
  if (H5Sget_simple_extent_dims(s.get(), &n, nullptr) < 0) {
    fail("cannot inspect dataset " + where);
  }
  // A corrupt dataspace can claim any size; no records column comes near 2^34 values (128 GiB).
  if (n > (hsize_t{1} << 34)) {
    fail("dataset " + where + " claims " + std::to_string(n) + " values (corrupt file?)");
  }
  std::vector<double> v(static_cast<std::size_t>(n));
  if (n > 0 && H5Dread(d.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    fail("cannot read dataset " + where);
  }
  return v;
}

}  // namespace demcal::records::h5
