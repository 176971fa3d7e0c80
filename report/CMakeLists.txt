# demcal::report: the model-against-DEM figures (gnuplot, run as a subprocess) and the HTML report
# page (docs/report.md).
demcal_add_library(report SOURCES
  src/figures.cpp
  src/gnuplot.cpp
  src/output_dir.cpp
  src/report.cpp
  src/util.cpp)
target_link_libraries(demcal_report
  PUBLIC demcal::records demcal::constitutive
  PRIVATE tomlplusplus::tomlplusplus fmt::fmt)
