#pragma once
// Cubic Hermite polynomials on a local time s in [0, T]:
//   p(s) = x0 + v0 s + a2 s^2 + a3 s^3, p(0) = x0, p'(0) = v0, p(T) = x1, p'(T) = v1.
// Every quantity is linear in the node values (x0, v0, x1, v1), so a polynomial is fully described
// by four scalar weights per derivative order; the same weights apply to each dimension.

namespace stride::spline {

// Weights of x0, v0, x1, v1 in one linear combination.
struct HermiteWeights {
  double x0 = 0.0, v0 = 0.0, x1 = 0.0, v1 = 0.0;
  template <typename V>
  V apply(const V& px0, const V& pv0, const V& px1, const V& pv1) const {
    return x0 * px0 + v0 * pv0 + x1 * px1 + v1 * pv1;
  }
};

// Weights of value, first, second and third derivative at local time s of a polynomial of
// duration T, and the partial derivatives of value, first and second derivative with respect
// to the duration T at fixed s (needed for optimized phase durations).
struct HermiteBasis {
  HermiteWeights pos, vel, acc, jerk;
  HermiteWeights pos_dT, vel_dT, acc_dT;
  HermiteWeights pos_dTdT;  // second derivative of the value with respect to T (exact Hessians)
};

inline HermiteBasis hermiteBasis(double s, double T) {
  const double iT = 1.0 / T, iT2 = iT * iT, iT3 = iT2 * iT, iT4 = iT3 * iT;
  const double s2 = s * s, s3 = s2 * s;
  HermiteBasis b;
  b.pos = {1.0 - 3.0 * s2 * iT2 + 2.0 * s3 * iT3, s - 2.0 * s2 * iT + s3 * iT2,
           3.0 * s2 * iT2 - 2.0 * s3 * iT3, -s2 * iT + s3 * iT2};
  b.vel = {-6.0 * s * iT2 + 6.0 * s2 * iT3, 1.0 - 4.0 * s * iT + 3.0 * s2 * iT2,
           6.0 * s * iT2 - 6.0 * s2 * iT3, -2.0 * s * iT + 3.0 * s2 * iT2};
  b.acc = {-6.0 * iT2 + 12.0 * s * iT3, -4.0 * iT + 6.0 * s * iT2, 6.0 * iT2 - 12.0 * s * iT3,
           -2.0 * iT + 6.0 * s * iT2};
  b.jerk = {12.0 * iT3, 6.0 * iT2, -12.0 * iT3, 6.0 * iT2};
  b.pos_dT = {6.0 * s2 * iT3 - 6.0 * s3 * iT4, 2.0 * s2 * iT2 - 2.0 * s3 * iT3,
              -6.0 * s2 * iT3 + 6.0 * s3 * iT4, s2 * iT2 - 2.0 * s3 * iT3};
  b.vel_dT = {12.0 * s * iT3 - 18.0 * s2 * iT4, 4.0 * s * iT2 - 6.0 * s2 * iT3,
              -12.0 * s * iT3 + 18.0 * s2 * iT4, 2.0 * s * iT2 - 6.0 * s2 * iT3};
  b.acc_dT = {12.0 * iT3 - 36.0 * s * iT4, 4.0 * iT2 - 12.0 * s * iT3,
              -12.0 * iT3 + 36.0 * s * iT4, 2.0 * iT2 - 12.0 * s * iT3};
  const double iT5 = iT4 * iT;
  b.pos_dTdT = {-18.0 * s2 * iT4 + 24.0 * s3 * iT5, -4.0 * s2 * iT3 + 6.0 * s3 * iT4,
                18.0 * s2 * iT4 - 24.0 * s3 * iT5, -2.0 * s2 * iT3 + 6.0 * s3 * iT4};
  return b;
}

}  // namespace stride::spline
