// The extension module demcal._demcal: the records reader, the parameter-file reader and the
// material-point driver of the C++ libraries, with their results as Python objects and numpy
// arrays (copies). The package demcal (python/demcal/__init__.py) re-exports it; docs/python.md
// is the user's description.
//
// Every error of untrusted input (a records file, a parameter file, a strain path) reaches Python
// as demcal.Error (a ValueError) with the library's one-line message; other failures keep
// pybind11's translation (std::runtime_error -> RuntimeError).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <variant>
#include <vector>

#include "demcal/common/printable.hpp"
#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/record.hpp"
#include "demcal/records/schema.hpp"

namespace py = pybind11;
namespace dc = demcal::constitutive;
namespace dr = demcal::records;

namespace {

// An input the binding itself refuses (a strain path it cannot read): demcal.Error like the
// libraries' own input errors.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

template <typename T>
py::array_t<T> to_array(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

template <typename Map>
py::dict to_dict(const Map& m) {
  py::dict d;
  for (const auto& [key, value] : m) {
    d[py::str(key)] = value;
  }
  return d;
}

// A snapshot as a Python object: the scalars as they are, each per-particle array (and the
// contact history) as a numpy array of its own.
struct PySnapshot {
  std::string name;
  double time = 0.0;
  std::int64_t step = 0;
  std::array<double, 3> lengths{};
  std::array<double, 3> reference_lengths{};
  double density = 0.0;
  std::size_t history_width = 0;
  py::dict arrays;  // x, y, z, vx, vy, vz, fx, fy, fz, radius, wx, ..., tz, contact_i, ...
};

PySnapshot to_python(const dr::Snapshot& s) {
  PySnapshot p{s.name,    s.time,          s.step,    s.lengths, s.reference_lengths,
               s.density, s.history_width, py::dict()};
  const std::vector<std::pair<const char*, const std::vector<double>*>> doubles = {
      {"x", &s.x},
      {"y", &s.y},
      {"z", &s.z},
      {"vx", &s.vx},
      {"vy", &s.vy},
      {"vz", &s.vz},
      {"fx", &s.fx},
      {"fy", &s.fy},
      {"fz", &s.fz},
      {"radius", &s.radius},
      {"wx", &s.wx},
      {"wy", &s.wy},
      {"wz", &s.wz},
      {"tx", &s.tx},
      {"ty", &s.ty},
      {"tz", &s.tz},
      {"contact_history", &s.contact_history}};
  for (const auto& [name, values] : doubles) {
    p.arrays[name] = to_array(*values);
  }
  p.arrays["contact_i"] = to_array(s.contact_i);
  p.arrays["contact_j"] = to_array(s.contact_j);
  return p;
}

// A test as a Python object; series and units keyed by column name in the file's column order.
struct PyTest {
  std::string name;
  std::string mode;
  std::array<double, 3> direction{};
  std::string start_state;
  bool complete = false;
  py::dict numbers;
  py::dict strings;
  py::dict series;
  py::dict units;
  std::vector<PySnapshot> snapshots;
};

PyTest to_python(const dr::TestRecord& t) {
  PyTest p;
  p.name = t.name;
  p.mode = std::string(dr::to_string(t.mode));
  p.direction = t.direction;
  p.start_state = t.start_state;
  p.complete = t.complete;
  p.numbers = to_dict(t.numbers);
  p.strings = to_dict(t.strings);
  for (const dr::Series& s : t.series.columns()) {
    p.series[py::str(s.name)] = to_array(s.values);
    p.units[py::str(s.name)] = s.unit;
  }
  for (const dr::Snapshot& s : t.snapshots) {
    p.snapshots.push_back(to_python(s));
  }
  return p;
}

// The run: its header (records::RunHeader) and tests; the checkpoint of an interrupted run too.
struct PyRun {
  std::string path;
  int schema_version = 0;
  std::string demcal_version;
  std::string config_text;
  std::uint64_t seed = 0;
  std::string start_time, end_time;
  std::string host;
  py::dict parameters;
  py::object quasi_static;  // None, or a dict of the three thresholds
  std::vector<PyTest> tests;
  std::optional<PyTest> checkpoint;
};

PyRun read_run(const std::string& path) {
  dr::RunRecord run;
  {
    const py::gil_scoped_release release;
    run = dr::read_run(path);
  }
  PyRun p;
  p.path = path;
  p.schema_version = run.schema_version;
  p.demcal_version = run.demcal_version;
  p.config_text = run.config_text;
  p.seed = run.seed;
  p.start_time = run.start_time;
  p.end_time = run.end_time;
  p.host = run.host;
  p.parameters = to_dict(run.parameters);
  p.quasi_static = py::none();
  if (run.quasi_static) {
    py::dict q;
    q["max_inertial_number"] = run.quasi_static->max_inertial_number;
    q["max_kinetic_ratio"] = run.quasi_static->max_kinetic_ratio;
    q["min_p_star"] = run.quasi_static->min_p_star;
    p.quasi_static = q;
  }
  for (const dr::TestRecord& t : run.tests) {
    p.tests.push_back(to_python(t));
  }
  if (run.checkpoint) {
    p.checkpoint = to_python(*run.checkpoint);
  }
  return p;
}

// A parameter file read by constitutive's reader, kept whole for predict().
struct PyParameters {
  std::string path;
  dc::ModelParameters params;

  [[nodiscard]] py::dict values() const {
    py::dict d;
    for (const dc::Parameter& p : params.parameters()) {
      d[py::str(p.name)] = p.value;
    }
    return d;
  }
  // The standard errors the file holds (only the parameters that have one).
  [[nodiscard]] py::dict errors() const {
    py::dict d;
    for (const dc::Parameter& p : params.parameters()) {
      if (p.std_error) {
        d[py::str(p.name)] = *p.std_error;
      }
    }
    return d;
  }
  [[nodiscard]] py::list fixed() const {
    py::list l;
    for (const dc::Parameter& p : params.parameters()) {
      if (p.fixed) {
        l.append(p.name);
      }
    }
    return l;
  }
  // name -> (lower, upper), None where a bound is absent.
  [[nodiscard]] py::dict bounds() const {
    py::dict d;
    for (const dc::Parameter& p : params.parameters()) {
      if (p.lower || p.upper) {
        d[py::str(p.name)] = py::make_tuple(p.lower ? py::cast(*p.lower) : py::none(),
                                            p.upper ? py::cast(*p.upper) : py::none());
      }
    }
    return d;
  }
};

PyParameters load_parameters(const std::string& path) {
  return PyParameters{path, dc::read_parameter_file(path)};
}

// ------------------------------------------------------------------------------------------------
// Strain paths, in the grammar of `demcal predict --segment` (docs/user-guide.md, "The path"):
// DIRECTION is iso, uni, d2, d3 or three numbers (positive = compression), AMOUNT a signed strain
// magnitude e, "nu=V" (to volume fraction V) or "dev=E" (signed deviatoric strain E); each segment
// starts at the volume fraction where the one before ends.

double parse_number(std::string_view text, const std::string& what) {
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) {
    throw InputError(what + ": expected a finite number, got \"" + demcal::common::printable(text) +
                     "\"");
  }
  return v;
}

using Direction = std::variant<std::string, std::array<double, 3>>;
using Amount = std::variant<double, std::string>;

dc::Vector3 direction_of(const Direction& direction, const std::string& what) {
  dc::Vector3 d{};
  if (const auto* name = std::get_if<std::string>(&direction)) {
    const auto mode = dc::parse_mode(*name);
    if (mode) {
      return dc::mode_direction(*mode);
    }
    const std::string_view text(*name);
    std::size_t start = 0;
    for (int i = 0; i < 3; ++i) {
      const std::size_t comma = text.find(',', start);
      if ((i < 2) != (comma != std::string_view::npos)) {
        throw InputError(what + ": expected iso, uni, d2, d3 or \"dx,dy,dz\", got \"" +
                         demcal::common::printable(text) + "\"");
      }
      d[i] =
          parse_number(text.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                          : comma - start),
                       what);
      start = comma + 1;
    }
  } else {
    d = std::get<std::array<double, 3>>(direction);
  }
  if (d == dc::Vector3{0.0, 0.0, 0.0} ||
      !(std::isfinite(d[0]) && std::isfinite(d[1]) && std::isfinite(d[2]))) {
    throw InputError(what + ": the direction must be finite and not zero");
  }
  return d;
}

dc::StrainSegment segment_of(const Direction& direction, const Amount& amount, double nu_now,
                             const std::string& label, const std::string& what) {
  const dc::Vector3 d = direction_of(direction, what);
  if (const auto* e = std::get_if<double>(&amount)) {
    if (!std::isfinite(*e)) {
      throw InputError(what + ": the strain magnitude must be finite");
    }
    return dc::StrainSegment{d, *e, label};
  }
  const std::string_view text(std::get<std::string>(amount));
  try {
    if (text.rfind("nu=", 0) == 0) {
      return dc::segment_to_volume_fraction(d, nu_now, parse_number(text.substr(3), what), label);
    }
    if (text.rfind("dev=", 0) == 0) {
      return dc::segment_by_deviatoric_strain(d, parse_number(text.substr(4), what), label);
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw InputError(what + ": " + e.what());
  }
  return dc::StrainSegment{d, parse_number(text, what), label};
}

// One segment of the Python path: a string "DIRECTION:AMOUNT" or a pair (direction, amount).
dc::StrainSegment segment_of(const py::handle& item, double nu_now, std::size_t index) {
  const std::string what = "segment " + std::to_string(index + 1);
  if (py::isinstance<py::str>(item)) {
    const auto spec = item.cast<std::string>();
    const std::string named = what + " (\"" + demcal::common::printable(spec) + "\")";
    const auto colon = spec.rfind(':');
    if (colon == std::string::npos) {
      throw InputError(named +
                       ": expected DIRECTION:AMOUNT, e.g. uni:nu=0.82, d2:dev=0.3 or "
                       "-1,0,1:0.1");
    }
    return segment_of(Direction(spec.substr(0, colon)), Amount(spec.substr(colon + 1)), nu_now,
                      spec, named);
  }
  try {
    const auto [direction, amount] = item.cast<std::pair<Direction, Amount>>();
    return segment_of(direction, amount, nu_now, {}, what);
  } catch (const py::cast_error&) {
    throw InputError(what +
                     ": expected \"DIRECTION:AMOUNT\" or a pair (direction, amount), "
                     "direction a mode name or three numbers, amount a number, "
                     "\"nu=V\" or \"dev=E\"");
  }
}

double volume_fraction_after(const dc::StrainSegment& s, double nu) {
  return nu * std::exp(-dc::volumetric_rate(s.direction) * s.magnitude);
}

// The columns of `demcal predict`'s CSV (constitutive::csv_columns()), each from its field.
struct SampleColumn {
  std::string_view name;
  double (*get)(const dc::PointSample&);
};
constexpr std::array<SampleColumn, 17> kSampleColumns = {{
    {"step", [](const dc::PointSample& p) { return static_cast<double>(p.step); }},
    {"segment", [](const dc::PointSample& p) { return static_cast<double>(p.segment); }},
    {"nu", [](const dc::PointSample& p) { return p.nu; }},
    {"eps_xx", [](const dc::PointSample& p) { return p.eps[0]; }},
    {"eps_yy", [](const dc::PointSample& p) { return p.eps[1]; }},
    {"eps_zz", [](const dc::PointSample& p) { return p.eps[2]; }},
    {"eps_v", [](const dc::PointSample& p) { return p.eps_v; }},
    {"eps_dev", [](const dc::PointSample& p) { return p.eps_dev; }},
    {"eps_dev_signed", [](const dc::PointSample& p) { return p.eps_dev_signed; }},
    {"p_star", [](const dc::PointSample& p) { return p.p_star; }},
    {"sigma_dev_star", [](const dc::PointSample& p) { return p.sigma_dev_star; }},
    {"s", [](const dc::PointSample& p) { return p.s; }},
    {"C_star", [](const dc::PointSample& p) { return p.C_star; }},
    {"phi_r", [](const dc::PointSample& p) { return p.phi_r; }},
    {"C", [](const dc::PointSample& p) { return p.C; }},
    {"F_d", [](const dc::PointSample& p) { return p.F_d; }},
    {"nu_c", [](const dc::PointSample& p) { return p.nu_c; }},
}};

py::dict predict(const PyParameters& params, const py::object& path, double nu0,
                 double max_increment, const std::optional<std::array<double, 3>>& reference,
                 double s0, double F0, std::optional<double> nu_c0) {
  const auto columns = dc::csv_columns();
  if (columns.size() != kSampleColumns.size()) {
    throw std::logic_error("demcal._demcal: the driver's CSV columns changed; update the binding");
  }
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] != kSampleColumns[i].name) {
      throw std::logic_error("demcal._demcal: the driver's CSV column " + std::string(columns[i]) +
                             " is not the binding's " + std::string(kSampleColumns[i].name));
    }
  }
  dc::DriverOptions options;
  options.nu0 = nu0;
  options.max_strain_increment = max_increment;
  options.s0 = s0;
  options.F0 = F0;
  options.nu_c0 = nu_c0;
  if (reference) {
    options.reference_direction = *reference;
  }
  std::string error;
  if (!options.is_valid(&error)) {
    throw InputError(error);
  }
  std::vector<dc::StrainSegment> segments;
  py::list items;
  if (py::isinstance<py::str>(path)) {
    items.append(path);
  } else {
    items = py::list(path);
  }
  double nu = nu0;
  for (std::size_t i = 0; i < items.size(); ++i) {
    segments.push_back(segment_of(items[i], nu, i));
    nu = volume_fraction_after(segments.back(), nu);
  }
  if (segments.empty()) {
    throw InputError("the path has no segment");
  }
  dc::Prediction pred;
  {
    const py::gil_scoped_release release;
    pred = dc::predict(params.params, segments, options);
  }
  // The warning of `demcal predict` for a path not coaxial with the reference direction.
  if (pred.max_off_axis_fraction > 1e-9) {
    const std::string message =
        "the path is not coaxial with the reference loading direction (largest off-axis "
        "fraction " +
        std::to_string(pred.max_off_axis_fraction) +
        "); the scalar anisotropy model uses only the projection on it";
    if (PyErr_WarnEx(PyExc_UserWarning, message.c_str(), 1) != 0) {
      throw py::error_already_set();
    }
  }
  py::dict out;
  for (const SampleColumn& c : kSampleColumns) {
    py::array_t<double> a(static_cast<py::ssize_t>(pred.samples.size()));
    double* data = a.mutable_data();
    for (const dc::PointSample& p : pred.samples) {
      *data++ = c.get(p);
    }
    out[py::str(std::string(c.name))] = a;
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(_demcal, m) {
  m.doc() = "demcal's records reader, parameter files and material-point driver (docs/python.md)";

  // demcal.Error for every refusal of input; pybind11's translator takes the pointer by value.
  static const py::exception<dr::ReadError> kError(m, "Error", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr e) {
    try {
      if (e) {
        std::rethrow_exception(std::move(e));
      }
    } catch (const dr::ReadError& x) {
      PyErr_SetString(kError.ptr(), x.what());
    } catch (const dc::ParameterError& x) {
      PyErr_SetString(kError.ptr(), x.what());
    } catch (const InputError& x) {
      PyErr_SetString(kError.ptr(), demcal::common::one_line(x.what()).c_str());
    } catch (const std::invalid_argument& x) {  // the driver's refusal of a path or an option
      PyErr_SetString(kError.ptr(), demcal::common::one_line(x.what()).c_str());
    }
  });

  py::class_<PySnapshot>(m, "Snapshot", "A particle snapshot of a test (records::Snapshot)")
      .def_readonly("name", &PySnapshot::name)
      .def_readonly("time", &PySnapshot::time)
      .def_readonly("step", &PySnapshot::step)
      .def_readonly("lengths", &PySnapshot::lengths)
      .def_readonly("reference_lengths", &PySnapshot::reference_lengths)
      .def_readonly("density", &PySnapshot::density)
      .def_readonly("history_width", &PySnapshot::history_width)
      .def_readonly("arrays", &PySnapshot::arrays)
      .def("__getattr__",
           [](const PySnapshot& s, const std::string& name) -> py::object {
             if (s.arrays.contains(name)) {
               return s.arrays[py::str(name)];
             }
             throw py::attribute_error("Snapshot has no attribute '" + name + "'");
           })
      .def("__repr__", [](const PySnapshot& s) {
        return "<demcal.Snapshot '" + demcal::common::printable(s.name) + "', " +
               std::to_string(py::len(s.arrays["x"])) + " particles>";
      });

  py::class_<PyTest>(m, "Test", "An element test of a run (records::TestRecord)")
      .def_readonly("name", &PyTest::name)
      .def_readonly("mode", &PyTest::mode)
      .def_readonly("direction", &PyTest::direction)
      .def_readonly("start_state", &PyTest::start_state)
      .def_readonly("complete", &PyTest::complete)
      .def_readonly("numbers", &PyTest::numbers)
      .def_readonly("strings", &PyTest::strings)
      .def_readonly("series", &PyTest::series)
      .def_readonly("units", &PyTest::units)
      .def_readonly("snapshots", &PyTest::snapshots)
      .def("__repr__", [](const PyTest& t) {
        return "<demcal.Test '" + demcal::common::printable(t.name) + "' (" + t.mode + "), " +
               std::to_string(py::len(t.series)) + " columns>";
      });

  py::class_<PyRun>(m, "Run", "A run record read from HDF5 (records::RunRecord)")
      .def_readonly("path", &PyRun::path)
      .def_readonly("schema_version", &PyRun::schema_version)
      .def_readonly("demcal_version", &PyRun::demcal_version)
      .def_readonly("config_text", &PyRun::config_text)
      .def_readonly("seed", &PyRun::seed)
      .def_readonly("start_time", &PyRun::start_time)
      .def_readonly("end_time", &PyRun::end_time)
      .def_readonly("host", &PyRun::host)
      .def_readonly("parameters", &PyRun::parameters)
      .def_readonly("quasi_static", &PyRun::quasi_static)
      .def_readonly("tests", &PyRun::tests)
      .def_readonly("checkpoint", &PyRun::checkpoint)
      .def(
          "test",
          [](const PyRun& r, const std::string& name) -> const PyTest& {
            for (const PyTest& t : r.tests) {
              if (t.name == name) {
                return t;
              }
            }
            throw py::key_error("no test '" + demcal::common::printable(name) + "' in " + r.path);
          },
          py::return_value_policy::reference_internal, py::arg("name"))
      .def("__repr__", [](const PyRun& r) {
        return "<demcal.Run " + demcal::common::printable(r.path) + ", " +
               std::to_string(r.tests.size()) + " tests>";
      });

  py::class_<PyParameters>(m, "Parameters", "A constitutive parameter file (ModelParameters)")
      .def_readonly("path", &PyParameters::path)
      .def_property_readonly("values", &PyParameters::values)
      .def_property_readonly("errors", &PyParameters::errors)
      .def_property_readonly("fixed", &PyParameters::fixed)
      .def_property_readonly("bounds", &PyParameters::bounds)
      .def_property_readonly("metadata",
                             [](const PyParameters& p) { return to_dict(p.params.metadata()); })
      .def("__repr__", [](const PyParameters& p) {
        return "<demcal.Parameters " + demcal::common::printable(p.path) + ", " +
               std::to_string(p.params.size()) + " parameters>";
      });

  m.def("read_run", &read_run, py::arg("path"),
        "Read and validate a records file (HDF5); demcal.Error for a file the reader refuses");
  m.def("load_parameters", &load_parameters, py::arg("path"),
        "Read a parameter file (TOML); demcal.Error for a file the reader refuses");
  m.def("predict", &predict, py::arg("params"), py::arg("path"), py::kw_only(),
        py::arg("nu0") = dc::DriverOptions{}.nu0,
        py::arg("max_increment") = dc::DriverOptions{}.max_strain_increment,
        py::arg("reference_direction") = py::none(), py::arg("s0") = 0.0, py::arg("F0") = 0.0,
        py::arg("nu_c0") = py::none(),
        "Integrate the model along a strain path (the segments of `demcal predict --segment`); "
        "a dict of numpy arrays, the columns of predict's CSV");
}
