cmake_minimum_required(VERSION 3.20)
project(umdms LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(UMDMS_OPENMP "Parallel shooting intervals with OpenMP" ON)
option(UMDMS_BENCH "Build the C++ benchmarks in bench/ (not for the Python package)" OFF)
option(UMDMS_PYTHON "Build the Python module umdms._core" ON)
option(UMDMS_TESTS "Build the C++ unit tests in tests/cpp (run by tests/test_cpp_core.py)" OFF)

if(UMDMS_PYTHON)
  find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
else()  # the interpreter only locates cmeel-eigen
  find_package(Python 3.10 REQUIRED COMPONENTS Interpreter)
endif()

# cmeel-eigen installs Eigen under its own prefix, which CMake does not search by itself.
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(CMEEL_PREFIX)
  string(REPLACE ":" ";" CMEEL_PREFIX "${CMEEL_PREFIX}")
  list(PREPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIX})
endif()
find_package(Eigen3 3.4 CONFIG REQUIRED)

set(UMDMS_CORE_SOURCES
  cpp/src/model.cpp
  cpp/src/model_io.cpp
  cpp/src/evaluate.cpp
  cpp/src/statics.cpp
  cpp/src/step_matrix.cpp
  cpp/src/generalized_alpha.cpp
  cpp/src/radau.cpp
  cpp/src/sensitivity.cpp
  cpp/src/integrator.cpp
  cpp/src/shooting.cpp
  cpp/src/transcription.cpp
  cpp/src/equality_kkt.cpp
  cpp/src/equality_kkt_qr.cpp)
set(UMDMS_BINDING_SOURCES
  cpp/bindings/module.cpp
  cpp/bindings/bind_settings.cpp
  cpp/bindings/bind_model.cpp
  cpp/bindings/bind_statics.cpp
  cpp/bindings/bind_integrator.cpp
  cpp/bindings/bind_shooting.cpp
  cpp/bindings/bind_transcription.cpp
  cpp/bindings/bind_sparse.cpp
  cpp/bindings/bind_equality_kkt.cpp)

if(UMDMS_OPENMP)
  find_package(OpenMP)
  if(NOT OpenMP_CXX_FOUND)
    message(WARNING "umdms: OpenMP not found; building serial (shooting intervals run one after another). "
                    "Install a compiler with OpenMP or pass -DUMDMS_OPENMP=OFF to silence this.")
  endif()
else()
  message(STATUS "umdms: OpenMP disabled (UMDMS_OPENMP=OFF)")
endif()

# The core as a static library; ARCH_FLAGS select the instruction set (empty: the compiler's default).
function(umdms_core_library target)
  add_library(${target} STATIC ${UMDMS_CORE_SOURCES})
  target_include_directories(${target} PUBLIC cpp/include)
  target_link_libraries(${target} PUBLIC Eigen3::Eigen)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden)
  # The parallel loop is the outer one (over shooting intervals); Eigen stays serial inside it.
  target_compile_definitions(${target} PUBLIC EIGEN_DONT_PARALLELIZE)
  target_compile_options(${target} PUBLIC ${ARGN})
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra)
  endif()
  if(UMDMS_OPENMP AND OpenMP_CXX_FOUND)
    target_link_libraries(${target} PUBLIC OpenMP::OpenMP_CXX)
    target_compile_definitions(${target} PUBLIC UMDMS_HAVE_OPENMP)
  endif()
endfunction()

umdms_core_library(umdms_core)

# An optional second build of the core for x86-64 CPUs with AVX2 and FMA (x86-64-v3: Intel since 2013,
# AMD since 2015). Eigen picks its kernels at compile time, so a portable module never uses them;
# umdms/__init__.py loads this module where the CPU has the instructions (umdms._cpu asks it), the
# baseline module elsewhere. Both are complete modules: Eigen's alignment rules differ between the two
# instruction sets, so no code is shared between them. It doubles the compile time of a source install,
# so it is off unless asked for (-Ccmake.define.UMDMS_X86_64_V3=ON; wheels for distribution turn it on).
include(CheckCXXCompilerFlag)
include(CheckCXXSourceCompiles)
set(UMDMS_X86_64_V3_AVAILABLE OFF)
option(UMDMS_X86_64_V3 "Also build umdms._core_x86_64_v3 (AVX2/FMA), loaded where the CPU has them" OFF)
if(UMDMS_X86_64_V3 AND UMDMS_PYTHON AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  check_cxx_compiler_flag("-march=x86-64-v3" UMDMS_HAVE_MARCH_V3)
  check_cxx_source_compiles("int main() { return __builtin_cpu_supports(\"x86-64-v3\") ? 0 : 1; }"
                            UMDMS_HAVE_CPU_SUPPORTS_V3)
  if(UMDMS_HAVE_MARCH_V3 AND UMDMS_HAVE_CPU_SUPPORTS_V3)
    set(UMDMS_X86_64_V3_AVAILABLE ON)
  endif()
endif()
if(UMDMS_X86_64_V3 AND NOT UMDMS_X86_64_V3_AVAILABLE)
  message(FATAL_ERROR "umdms: UMDMS_X86_64_V3=ON needs an x86-64 compiler with -march=x86-64-v3 and "
                      "__builtin_cpu_supports(\"x86-64-v3\") (GCC >= 12, Clang >= 16), and the Python module")
endif()
if(UMDMS_X86_64_V3)
  umdms_core_library(umdms_core_x86_64_v3 -march=x86-64-v3)
endif()

if(UMDMS_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core ${UMDMS_BINDING_SOURCES})
  target_compile_definitions(_core PRIVATE UMDMS_MODULE_NAME=_core UMDMS_CORE_BUILD="baseline")
  target_link_libraries(_core PRIVATE umdms_core)
  install(TARGETS _core DESTINATION umdms)
  if(UMDMS_X86_64_V3)
    pybind11_add_module(_core_x86_64_v3 ${UMDMS_BINDING_SOURCES})
    target_compile_definitions(_core_x86_64_v3 PRIVATE UMDMS_MODULE_NAME=_core_x86_64_v3
                                                       UMDMS_CORE_BUILD="x86-64-v3")
    target_link_libraries(_core_x86_64_v3 PRIVATE umdms_core_x86_64_v3)
    pybind11_add_module(_cpu cpp/bindings/cpu.cpp)
    install(TARGETS _core_x86_64_v3 _cpu DESTINATION umdms)
  endif()
endif()

if(UMDMS_BENCH)
  add_subdirectory(bench)
endif()
if(UMDMS_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()
