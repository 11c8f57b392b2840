// Sines and cosines of many angles at once through xsimd (AVX2 where the CPU has it, SSE2
// otherwise; picked once at load time). Every value goes through the same batch code, so a
// result does not depend on the value's position in the array.
#pragma once

#include <cstddef>

namespace hp {

/// s[i] = sin(x[i]), c[i] = cos(x[i]) for i < n (x in rad; within 1 ulp-class of libm).
void sincos_batch(const double* x, double* s, double* c, std::size_t n);

/// The instruction set sincos_batch uses here ("avx2" or "sse2").
const char* sincos_batch_arch();

}  // namespace hp
