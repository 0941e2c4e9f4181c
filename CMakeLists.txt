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

add_library(umdms_core STATIC
  cpp/src/model.cpp
  cpp/src/model_io.cpp
  cpp/src/evaluate.cpp
  cpp/src/statics.cpp
  cpp/src/generalized_alpha.cpp
  cpp/src/sensitivity.cpp
  cpp/src/integrator.cpp
  cpp/src/shooting.cpp
  cpp/src/transcription.cpp
  cpp/src/equality_kkt.cpp)
target_include_directories(umdms_core PUBLIC cpp/include)
target_link_libraries(umdms_core PUBLIC Eigen3::Eigen)
set_target_properties(umdms_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The parallel loop is the outer one (over shooting intervals); Eigen stays serial inside it.
target_compile_definitions(umdms_core PUBLIC EIGEN_DONT_PARALLELIZE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(umdms_core PRIVATE -Wall -Wextra)
endif()

if(UMDMS_OPENMP)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(umdms_core PUBLIC OpenMP::OpenMP_CXX)
    target_compile_definitions(umdms_core PUBLIC UMDMS_HAVE_OPENMP)
  else()
    message(WARNING "umdms: OpenMP not found; building serial (shooting intervals run one after another). "
                    "Install a compiler with OpenMP or pass -DUMDMS_OPENMP=OFF to silence this.")
  endif()
else()
  message(STATUS "umdms: OpenMP disabled (UMDMS_OPENMP=OFF)")
endif()

if(UMDMS_PYTHON)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core
    cpp/bindings/module.cpp
    cpp/bindings/bind_model.cpp
    cpp/bindings/bind_statics.cpp
    cpp/bindings/bind_integrator.cpp
    cpp/bindings/bind_shooting.cpp
    cpp/bindings/bind_transcription.cpp
    cpp/bindings/bind_sparse.cpp
    cpp/bindings/bind_equality_kkt.cpp)
  target_link_libraries(_core PRIVATE umdms_core)
  install(TARGETS _core DESTINATION umdms)
endif()

if(UMDMS_BENCH)
  add_subdirectory(bench)
endif()
