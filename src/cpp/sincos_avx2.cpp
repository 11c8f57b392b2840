// AVX2 instance of the sincos kernel; this file alone is compiled with -mavx2 (CMakeLists.txt)
// and is called only where the CPU reports AVX2 (sincos_batch.cpp).
#include "sincos_kernel.hpp"

#if defined(__x86_64__)
namespace hp::detail {
void sincos_avx2(const double* x, double* s, double* c, std::size_t n) {
  sincos_kernel<xsimd::avx2>(x, s, c, n);
}
}  // namespace hp::detail
#endif
