// Gas-particle drag, Eq. (13)-(16) of the seed paper: Dallavalle's single-sphere coefficient with
// Di Felice's voidage correction.
//
// Departure from the printed text (Eq. 13): the paper prints the prefactor 1/16. With it a Table 1
// particle would settle faster than Stokes' law allows although Dallavalle's C_d exceeds 24/Re, so
// it is a misprint; the single-sphere drag is C_d (pi d^2 / 4) rho_g |w| w / 2, i.e. prefactor 1/8.
//
// Form of Di Felice's law used (Di Felice 1994, as in Xu & Yu 1997 and Hoomans et al. 1996): the
// single-sphere drag is evaluated with the superficial slip eps_g (u - v), and multiplied by
// eps_g^(-delta):
//   f_d = (pi d^2 / 8) C_d0(Re_s) rho_g eps_g^2 |u - v| (u - v) eps_g^(-delta(Re_s)),
//   Re_s = eps_g rho_g d |u - v| / mu_g.
// This is the form Di Felice fitted his data with; at eps_g -> 1 it reduces exactly to the
// single-sphere drag. The printed Eq. (13) omits eps_g^2 and Eq. (15) uses the interstitial slip;
// in the dilute riser (eps_g > 0.95) the two differ by less than 10%.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace riser::solver {

// Eq. (14): Dallavalle's drag coefficient of a single sphere, C_d0 = (0.63 + 4.8 / sqrt(Re))^2.
inline double DallavalleCd(double re) {
  const double s = 0.63 + 4.8 / std::sqrt(re);
  return s * s;
}

// Eq. (16): Di Felice's voidage exponent delta = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2).
inline double DiFeliceExponent(double re) {
  const double a = 1.5 - std::log10(re);
  return 3.7 - 0.65 * std::exp(-0.5 * a * a);
}

// Eq. (13)-(16) written as a linear drag law f_d = K (u_g - v) on one real particle: returns the
// drag coefficient K [kg/s] of the Di Felice form above for the slip speed |u_g - v| [m/s] and the
// local void fraction eps_g. C_d0 |w| is evaluated as (0.63 sqrt|w| + 4.8 sqrt(mu / (eps_g rho_g
// d)))^2, identical to Eq. (14) times |w| but finite at zero slip, where K tends to the
// creeping-flow value (pi/8) 23.04 d mu eps_g^(1 - 3.7) (2.88 pi d mu at eps_g = 1, i.e. 0.96 of
// Stokes' 3 pi d mu). log_eps_g = ln(eps_g) is passed in so that a caller evaluating K several
// times at one eps_g computes it once.
inline double DiFeliceDragCoefficient(double d, double rho_g, double mu, double eps_g,
                                      double log_eps_g, double slip_speed) {
  constexpr double kPiOver8 = 0.39269908169872415481;
  const double s = 0.63 * std::sqrt(slip_speed) + 4.8 * std::sqrt(mu / (eps_g * rho_g * d));
  double voidage = 1.0;  // eps_g^2 (superficial slip squared) times eps_g^(-delta)
  if (eps_g != 1.0) {
    const double re_s = eps_g * rho_g * d * slip_speed / mu;
    // Eq. (16) tends to 3.7 as Re -> 0 (the Gaussian in log10 Re vanishes); avoid log10(0).
    const double delta = re_s > 1e-300 ? DiFeliceExponent(re_s) : 3.7;
    voidage = std::exp((2.0 - delta) * log_eps_g);
  }
  return kPiOver8 * d * d * rho_g * s * s * voidage;
}

// DiFeliceDragCoefficient for a block of kDragBlock parcels at once, vectorised with Eigen, in
// place of four libm calls per parcel. Writes K [kg/s] per parcel.
//  - The Cd part, (pi d^2 / 8) rho_g s^2 with s = 0.63 sqrt|w| + 4.8 sqrt(mu / (eps_g rho_g d)),
//    is evaluated in double (SSE2 packets of two), term by term as the scalar function.
//  - The voidage factor eps_g^(2 - delta(Re_s)) of Eq. (16) is evaluated in single precision
//    (packets of four), because in double its two logarithms and two exponentials dominate the
//    cost of the drag (docs/performance.md). Float gives it to ~1e-7 relative (the test bounds
//    it), five orders below the scatter of Di Felice's fit (a few per cent), and the same bits on
//    every x86-64 machine: the packet operations are IEEE operations fixed at compile time
//    (docs/determinism.md). At eps_g = 1 the factor is exactly 1 (log 1 = 0, exp 0 = 1), so the
//    dilute limit, the single-sphere law and the terminal-velocity test stay exact to double
//    rounding.
// Every element of the block goes through the packet path (kDragBlock is a multiple of both packet
// sizes, no scalar tail), so a parcel's K does not depend on where in a block it falls: callers
// fill unused slots with any finite eps_g in (0, 1] and slip >= 0. The slip comes in squared,
// |u_g - v|^2, so that its square root is taken here in packets too (sqrt is correctly rounded:
// the same bits either way).
inline constexpr int kDragBlock = 64;

// The square root of a block of doubles, correctly rounded on every ISA: a plain loop of
// std::sqrt, which GCC vectorises (-fno-math-errno) to sqrtpd at the build's width. Eigen's
// Array::sqrt() is not used because with EIGEN_FAST_MATH (its default) the AVX-512 packet sqrt
// is rsqrt14 and two Newton steps, off in the last bits (the AVX2 one is sqrtpd), and with
// EIGEN_FAST_MATH=0 Eigen 3.4 marks the AVX-512 double sqrt unvectorised and the whole block
// expression falls back to scalar code.
template <int N>
inline Eigen::Array<double, N, 1> CorrectlyRoundedSqrt(const Eigen::Array<double, N, 1>& x) {
  Eigen::Array<double, N, 1> out;
  for (int i = 0; i < N; ++i) out[i] = std::sqrt(x[i]);
  return out;
}

// e^x element by element for a block of floats, by Eigen's generic single-precision exp
// (internal::pexp_float: Cephes' polynomial after a two-part ln 2 reduction) on its widest
// packet. It is what Array::exp() runs on SSE and AVX2 packets. On AVX-512, Eigen 3.4 instead
// specialises pexp<Packet16f> with another reduction (one fused ln 2 step) and clamp, whose last
// bits differ; calling the generic function on every ISA keeps the drag, hence a run, the same
// bits in an AVX2 (x86-64-v3) and an AVX-512 (x86-64-v4) build. Every step of pexp_float is an
// IEEE packet operation lane by lane, so the packet width does not change a lane's result.
template <int N>
inline Eigen::Array<float, N, 1> GenericExp(const Eigen::Array<float, N, 1>& x) {
  using Packet = Eigen::internal::packet_traits<float>::type;
  constexpr int kWidth = Eigen::internal::packet_traits<float>::size;
  static_assert(N % kWidth == 0, "GenericExp: the block must be whole packets");
  Eigen::Array<float, N, 1> out;
  for (int i = 0; i < N; i += kWidth) {
    const Packet p = Eigen::internal::ploadu<Packet>(x.data() + i);
    Eigen::internal::pstoreu(out.data() + i, Eigen::internal::pexp_float(p));
  }
  return out;
}

inline void DiFeliceDragCoefficientBlock(double d, double rho_g, double mu, const double* eps_g_in,
                                         const double* slip_sq_in, double* k_out) {
  using Block = Eigen::Array<double, kDragBlock, 1>;
  using BlockF = Eigen::Array<float, kDragBlock, 1>;
  const Eigen::Map<const Block> eps_g(eps_g_in);
  const Block slip = CorrectlyRoundedSqrt<kDragBlock>(Eigen::Map<const Block>(slip_sq_in));
  constexpr double kPiOver8 = 0.39269908169872415481;
  constexpr float kInvLn10 = 0.43429448190325182765f;
  const Block s = 0.63 * CorrectlyRoundedSqrt<kDragBlock>(slip) +
                  4.8 * CorrectlyRoundedSqrt<kDragBlock>(mu / (rho_g * d) / eps_g);
  // Re_s >= 1e-30 (float's normal range): there exp(-a^2 / 2) with a = 31.5 underflows to 0 and
  // delta = 3.7, the Re -> 0 limit of Eq. (16), as the scalar form's 1e-300 floor gives.
  // The casts are materialised first: Eigen 3.4 does not vectorise a log of a cast expression
  // (it fell back to a scalar logf per element).
  const BlockF eps_f = eps_g.cast<float>();
  const BlockF re_f = (eps_g * (rho_g * d / mu) * slip).cast<float>();
  const BlockF log_eps = eps_f.log();
  const BlockF re_s = re_f.max(1e-30f);
  const BlockF a = 1.5f - kInvLn10 * re_s.log();
  const BlockF delta = 3.7f - 0.65f * GenericExp<kDragBlock>(-0.5f * a * a);
  const BlockF voidage = GenericExp<kDragBlock>((2.0f - delta) * log_eps);
  Eigen::Map<Block> k(k_out);
  k = (kPiOver8 * d * d * rho_g) * s * s * voidage.cast<double>();
}

inline double DiFeliceDragCoefficient(double d, double rho_g, double mu, double eps_g,
                                      double slip_speed) {
  return DiFeliceDragCoefficient(d, rho_g, mu, eps_g, std::log(eps_g), slip_speed);
}

// Stokes relaxation time of a particle, tau_p = rho_s d^2 / (18 mu) [s].
inline double StokesRelaxationTime(double rho_s, double d, double mu) {
  return rho_s * d * d / (18.0 * mu);
}

// Terminal settling speed [m/s] of a single sphere in still gas (eps_g = 1) under Eq. (12)-(14):
// weight less buoyancy (pi/6) d^3 (rho_s - rho_g) g balances (pi d^2 / 8) C_d0 rho_g w^2. With
// sqrt(C_d0) = 0.63 + 4.8 sqrt(mu / (rho_g d w)) the balance is a quadratic in s = sqrt(w):
//   0.63 s^2 + 4.8 sqrt(mu / (rho_g d)) s - A = 0,   A = sqrt(8 m g' / (pi d^2 rho_g)),
// solved here in closed form (no iteration).
double TerminalVelocity(double rho_s, double rho_g, double d, double mu, double gravity);

}  // namespace riser::solver
