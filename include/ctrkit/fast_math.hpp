// sin and cos together, for the integrators' inner loop.
//
// glibc's sincos is correct for any argument but costs ~20 ns; the torsion
// right-hand side needs one per tube per stage. Here: Cody-Waite reduction by
// pi/2 with a three-part constant, then Taylor polynomials on [-pi/4, pi/4]
// (truncation below 5e-17). Accurate to a few ulp for |x| < 1e5 (tested against
// std::sin/std::cos); larger or non-finite arguments fall back to the library.
#pragma once

#include <cmath>
#include <cstring>

namespace ctrkit {

/// fast_sincos's reduction and polynomials, for a double or for a vector of doubles
/// (the SIMD lanes of tip_lanes.cpp): the sine and cosine of the reduced argument, and
/// `shifted`, whose low mantissa bits hold the quadrant. By reference: a vector passed
/// by value to a copy compiled for another instruction set would arrive garbled.
template <class T>
inline void sincos_reduced(const T& x, T& sr, T& cr, T& shifted) {
  constexpr double kTwoOverPi = 0.63661977236758134308;
  // pi/2 = P1 + P2 + P3; P1 and P2 have trailing zero bits so k * P1, k * P2 are exact.
  constexpr double P1 = 1.5707963267341256e+00;
  constexpr double P2 = 6.07710050630396597660e-11;
  constexpr double P3 = 2.02226624879595063154e-21;
  // Round to nearest by the 1.5 * 2^52 trick: the integer lands in the low
  // mantissa bits, which also give the quadrant.
  constexpr double kShift = 6755399441055744.0;
  shifted = x * kTwoOverPi + kShift;
  const T k = shifted - kShift;
  const T r = ((x - k * P1) - k * P2) - k * P3;
  const T r2 = r * r;
  // sin r = r (1 - r^2/3! + r^4/5! - ... - r^14/15!)
  T ps = r2 * -7.6471637318198164759e-13 + 1.6059043836821614599e-10;  // -1/15!, 1/13!
  ps = ps * r2 - 2.5052108385441718775e-08;  // -1/11!
  ps = ps * r2 + 2.7557319223985890653e-06;  // 1/9!
  ps = ps * r2 - 1.9841269841269841270e-04;  // -1/7!
  ps = ps * r2 + 8.3333333333333333333e-03;  // 1/5!
  ps = ps * r2 - 1.6666666666666666667e-01;  // -1/3!
  sr = r + r * r2 * ps;
  // cos r = 1 - r^2/2! + r^4/4! - ... + r^16/16!
  T pc = r2 * 4.7794773323873852974e-14 - 1.1470745597729724714e-11;  // 1/16!, -1/14!
  pc = pc * r2 + 2.0876756987868098979e-09;  // 1/12!
  pc = pc * r2 - 2.7557319223985890653e-07;  // -1/10!
  pc = pc * r2 + 2.4801587301587301587e-05;  // 1/8!
  pc = pc * r2 - 1.3888888888888888889e-03;  // -1/6!
  pc = pc * r2 + 4.1666666666666666667e-02;  // 1/4!
  cr = 1.0 - 0.5 * r2 + r2 * r2 * pc;
}

inline void fast_sincos(double x, double& s, double& c) {
  if (!(std::fabs(x) < 1e5)) {
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  double sr, cr, shifted;
  sincos_reduced(x, sr, cr, shifted);
  long long bits;
  std::memcpy(&bits, &shifted, sizeof bits);
  // Quadrant k mod 4, without branches: odd quadrants swap sin and cos,
  // quadrants 1 and 2 negate cos, 2 and 3 negate sin.
  const int q = static_cast<int>(bits & 3);
  const double a = (q & 1) ? cr : sr;
  const double b = (q & 1) ? sr : cr;
  s = (q & 2) ? -a : a;
  c = ((q + 1) & 2) ? -b : b;
}

}  // namespace ctrkit
