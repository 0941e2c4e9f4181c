// umdms._cpu: whether this CPU runs the x86-64-v3 build of the core (umdms._core_x86_64_v3). A module
// of its own, so that the choice is made before either core module (which register the same C++
// types with pybind11) is imported. Built only where that build exists (x86-64, GCC >= 12 or Clang >= 16).
#include <pybind11/pybind11.h>

PYBIND11_MODULE(_cpu, m) {
  m.doc() = "CPU features that select the build of umdms's C++ core.";
  m.def(
      "supports_x86_64_v3", [] { return static_cast<bool>(__builtin_cpu_supports("x86-64-v3")); },
      "True when the CPU (and the OS) support the x86-64-v3 instructions: AVX, AVX2, BMI1/2, F16C, FMA, "
      "LZCNT, MOVBE, XSAVE.");
}
