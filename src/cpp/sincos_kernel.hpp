// The xsimd kernel behind sincos_batch, instantiated once per instruction set in its own
// translation unit (sincos_sse2.cpp, sincos_avx2.cpp: compiled with that set's flags).
#pragma once

#include <xsimd/xsimd.hpp>

#include <cstddef>

namespace hp::detail {

template <class Arch>
void sincos_kernel(const double* x, double* s, double* c, std::size_t n) {
  using B = xsimd::batch<double, Arch>;
  constexpr std::size_t k = B::size;
  std::size_t i = 0;
  for (; i + k <= n; i += k) {
    const auto [sb, cb] = xsimd::sincos(B::load_unaligned(x + i));
    sb.store_unaligned(s + i);
    cb.store_unaligned(c + i);
  }
  if (i == n) return;
  // The tail through one padded batch (the same code as the full batches).
  alignas(64) double xt[k] = {}, st[k], ct[k];
  for (std::size_t j = i; j < n; ++j) xt[j - i] = x[j];
  const auto [sb, cb] = xsimd::sincos(B::load_aligned(xt));
  sb.store_aligned(st);
  cb.store_aligned(ct);
  for (std::size_t j = i; j < n; ++j) {
    s[j] = st[j - i];
    c[j] = ct[j - i];
  }
}

void sincos_sse2(const double* x, double* s, double* c, std::size_t n);
void sincos_avx2(const double* x, double* s, double* c, std::size_t n);

}  // namespace hp::detail
