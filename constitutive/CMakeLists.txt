# demcal::constitutive: the laws as pure functions templated on the scalar (double and ceres::Jet),
# the nu-dependent forms, the parameter type with its TOML read/write, and the material-point
# driver. Knows nothing of files except the parameter file; depends on no solver (Ceres is used by
# the tests and by calibration only).
demcal_add_library(constitutive SOURCES
  src/driver.cpp
  src/forms.cpp
  src/parameters.cpp)
target_link_libraries(demcal_constitutive
  PUBLIC Eigen3::Eigen
  PRIVATE demcal::common tomlplusplus::tomlplusplus)
