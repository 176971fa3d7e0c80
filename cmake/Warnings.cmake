# demcal_set_warnings(target): the project's warning set; -Werror when DEMCAL_WERROR is on (CI).
function(demcal_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(DEMCAL_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  # No errno from math functions: lets sqrt compile to one instruction in the contact loop.
  target_compile_options(${target} PRIVATE -fno-math-errno)
  if(DEMCAL_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
endfunction()

# demcal_add_library(name SOURCES ...): a module library demcal_<name> with alias demcal::<name>,
# public headers under <name>/include, exported for find_package(demcal).
function(demcal_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES" ${ARGN})
  if(ARG_SOURCES)
    add_library(demcal_${name} ${ARG_SOURCES})
    set(_scope PUBLIC)
    demcal_set_warnings(demcal_${name})
  else()
    add_library(demcal_${name} INTERFACE)
    set(_scope INTERFACE)
  endif()
  add_library(demcal::${name} ALIAS demcal_${name})
  set_target_properties(demcal_${name} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(demcal_${name} ${_scope}
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(demcal_${name} ${_scope} cxx_std_20)
  set_property(GLOBAL APPEND PROPERTY DEMCAL_EXPORTED_TARGETS demcal_${name})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
