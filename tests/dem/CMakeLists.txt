demcal_add_test(dem
  SOURCES
    cell_test.cpp
    checkpoint_test.cpp
    contact_law_test.cpp
    contact_laws_test.cpp
    energy_test.cpp
    force_kernel_test.cpp
    frictional_physics_test.cpp
    frictional_system_test.cpp
    generate_test.cpp
    huge_pages_test.cpp
    measure_models_test.cpp
    measure_test.cpp
    neighbor_list_test.cpp
    protocol_test.cpp
    reference_test.cpp
    rotation_test.cpp
  LIBS demcal::dem demcal::records demcal::run)
# huge_pages_test.cpp tests an internal helper of the engine.
target_include_directories(test_dem PRIVATE ${PROJECT_SOURCE_DIR}/dem/src)
