# demcal::calibration: data selection from records, the least-squares engine (Ceres, with an NLopt
# global start and the covariance), the isotropic and anisotropy blocks, quality and
# cross-validation, and the calibrated parameter file with its report (records digest: OpenSSL's
# SHA-256). docs/calibration.md.
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)
demcal_add_library(calibration SOURCES
  src/anisotropy.cpp
  src/calibrate.cpp
  src/fit_common.cpp
  src/isotropic.cpp
  src/least_squares.cpp
  src/replicas.cpp
  src/report_toml.cpp
  src/selection.cpp
  src/sha256.cpp)
target_link_libraries(demcal_calibration
  PUBLIC demcal::constitutive demcal::records Ceres::ceres Eigen3::Eigen
  PRIVATE NLopt::nlopt OpenSSL::Crypto tomlplusplus::tomlplusplus)
add_dependencies(demcal_calibration demcal_version)
