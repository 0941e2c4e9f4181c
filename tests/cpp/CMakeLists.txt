# C++ unit tests of the core, without Python: configured from the top-level CMakeLists with
# -DUMDMS_TESTS=ON (tests/test_cpp_core.py does that and runs ctest).
foreach(name test_equality_kkt test_generalized_alpha test_radau)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE umdms_core)
  add_test(NAME ${name} COMMAND ${name})
endforeach()
