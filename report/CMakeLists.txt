# demcal::report: figures (gnuplot) and the report page.
# The module has no sources yet; the target exists so that the layout and link graph are in place.
add_library(demcal_report INTERFACE)
add_library(demcal::report ALIAS demcal_report)
