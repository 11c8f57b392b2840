// SSE2 instance of the sincos kernel (the x86-64 baseline: every CPU has it).
#include "sincos_kernel.hpp"

#if defined(__x86_64__)
namespace hp::detail {
void sincos_sse2(const double* x, double* s, double* c, std::size_t n) {
  sincos_kernel<xsimd::sse2>(x, s, c, n);
}
}  // namespace hp::detail
#endif
