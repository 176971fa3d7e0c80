# End-to-end checks of the demcal executable.
add_test(NAME cli.version COMMAND demcal --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "^demcal [0-9]+\\.[0-9]+\\.[0-9]+")
add_test(NAME cli.no_subcommand COMMAND demcal)
set_tests_properties(cli.no_subcommand PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.smoke COMMAND demcal smoke -n 200 --nu 0.7 --rate-tc 1e-3)
set_tests_properties(cli.smoke PROPERTIES PASS_REGULAR_EXPRESSION "relaxed .* nu 0\\.70")

demcal_add_test(cli SOURCES test_simulate.cpp LIBS demcal::records)
target_compile_definitions(test_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
add_dependencies(test_cli demcal)
