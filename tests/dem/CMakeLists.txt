demcal_add_test(dem
  SOURCES
    test_cell.cpp
    test_contact_law.cpp
    test_contact_laws.cpp
    test_energy.cpp
    test_force_kernel.cpp
    test_generate.cpp
    test_huge_pages.cpp
    test_measure.cpp
    test_neighbor_list.cpp
    test_protocol.cpp
    test_reference.cpp
    test_rotation.cpp
  LIBS demcal::dem)
# test_huge_pages.cpp tests an internal helper of the engine.
target_include_directories(test_dem PRIVATE ${PROJECT_SOURCE_DIR}/dem/src)
