# Tests of demcal::report: figures, CSV data, the HTML page, gnuplot errors; and `demcal report`
# end to end on a tiny run.
demcal_add_test(report SOURCES report_test.cpp LIBS demcal::report demcal::records)
target_compile_definitions(test_report PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
add_dependencies(test_report demcal)
# Some tests check internal helpers of the report (report/src: CSV cells, script numbers, the
# staging folder's name, the probe write).
target_include_directories(test_report PRIVATE ${PROJECT_SOURCE_DIR}/report/src)
