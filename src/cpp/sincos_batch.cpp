// Picks the sincos kernel for this CPU once, at load time.
#include "sincos_batch.hpp"

#include "sincos_kernel.hpp"

namespace hp {
namespace {
#if defined(__x86_64__)
// GCC's CPU check (also what target_clones dispatch on): AVX2 in the CPU and enabled by the OS.
bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
}
const bool kAvx2 = cpu_has_avx2();
void kernel(const double* x, double* s, double* c, std::size_t n) {
  if (kAvx2)
    detail::sincos_avx2(x, s, c, n);
  else
    detail::sincos_sse2(x, s, c, n);
}
#else
const bool kAvx2 = false;
void kernel(const double* x, double* s, double* c, std::size_t n) {
  detail::sincos_kernel<xsimd::default_arch>(x, s, c, n);
}
#endif
}  // namespace

void sincos_batch(const double* x, double* s, double* c, std::size_t n) { kernel(x, s, c, n); }

const char* sincos_batch_arch() { return kAvx2 ? "avx2" : "sse2"; }

}  // namespace hp
