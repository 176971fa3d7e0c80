# demcal::calibration: residuals, Ceres problems, NLopt global start, parameter files.
# The module has no sources yet; the target exists so that the layout and link graph are in place.
add_library(demcal_calibration INTERFACE)
add_library(demcal::calibration ALIAS demcal_calibration)
