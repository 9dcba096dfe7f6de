#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "skilltransfer/errors.hpp"
#include "skilltransfer/recognition/live_tick.hpp"

using namespace skilltransfer;
using namespace skilltransfer::recognition;

namespace {

// Monomial coefficients of log N(x; mu, s^2 I): -|x|^2 / (2 s^2) + mu.x / s^2 + c.
Eigen::Matrix<double, 1, 10> iso_coef(const Eigen::Vector3d& mu, double s) {
  const double p = 1.0 / (s * s);
  Eigen::Matrix<double, 1, 10> c;
  c << -0.5 * p, 0, 0, -0.5 * p, 0, -0.5 * p, p * mu[0], p * mu[1], p * mu[2],
      -0.5 * p * mu.squaredNorm() - 1.5 * std::log(2 * M_PI * s * s);
  return c;
}

double log_normal(const Eigen::Vector3d& x, const Eigen::Vector3d& mu, double s) {
  return -0.5 * (x - mu).squaredNorm() / (s * s) - 1.5 * std::log(2 * M_PI * s * s);
}

struct Toy {
  // Two models of two states: means, spreads, start weights, transitions.
  std::vector<std::vector<Eigen::Vector3d>> mu{{{0, 0, 0}, {0.01, 0, 0}}, {{0, 0.01, 0}, {0.02, 0.01, 0.005}}};
  std::vector<std::vector<double>> s{{0.004, 0.003}, {0.005, 0.002}};
  std::vector<std::vector<double>> start{{0.7, 0.3}, {0.4, 0.6}};
  std::vector<Eigen::Matrix2d> A;
  Toy() {
    Eigen::Matrix2d a0, a1;
    a0 << 0.8, 0.2, 0.0, 1.0;
    a1 << 0.6, 0.4, 0.1, 0.9;
    A = {a0, a1};
  }
  ModelBank bank() const {
    Eigen::MatrixXd coef(4, 10), ls(2, 2), tm(2, 4);
    for (int k = 0; k < 2; ++k)
      for (int i = 0; i < 2; ++i) {
        coef.row(2 * k + i) = iso_coef(mu[k][i], s[k][i]);
        ls(k, i) = std::log(start[k][i]);
        for (int j = 0; j < 2; ++j) tm(k, 2 * i + j) = A[k](i, j);
      }
    return ModelBank(coef, ls, tm);
  }
  // P(window | model k) by summing over every state path (N^T of them), in probability space.
  double brute(int k, const std::vector<Eigen::Vector3d>& x) const {
    const int T = static_cast<int>(x.size());
    double total = 0.0;
    for (int code = 0; code < (1 << T); ++code) {
      int prev = code & 1;
      double p = start[k][prev] * std::exp(log_normal(x[0], mu[k][prev], s[k][prev]));
      for (int t = 1; t < T; ++t) {
        const int st = (code >> t) & 1;
        p *= A[k](prev, st) * std::exp(log_normal(x[t], mu[k][st], s[k][st]));
        prev = st;
      }
      total += p;
    }
    return std::log(total);
  }
};

}  // namespace

TEST(LiveTick, ExitParameterClosedForm) {
  const Eigen::Vector3d c(0, 0, 0), a(0, 0, 0), b(2, 0, 0);
  EXPECT_DOUBLE_EQ(exit_parameter(c, a, b, 1.0), 0.5);
  EXPECT_DOUBLE_EQ(exit_parameter(c, a, Eigen::Vector3d(0.5, 0, 0), 1.0), -1.0);  // ends inside
  EXPECT_DOUBLE_EQ(exit_parameter(c, a, a, 1.0), -1.0);                            // no motion
}

TEST(LiveTick, ResamplerOnALineGivesMultiplesOfR) {
  OnlineResampler r(0.01);
  std::vector<Eigen::Vector3d> out, all;
  for (int i = 0; i <= 100; ++i) {  // 0 .. 0.0505 m along x in steps of 0.505 mm
    r.push(Eigen::Vector3d(0.000505 * i, 0, 0), out);
    all.insert(all.end(), out.begin(), out.end());
  }
  ASSERT_EQ(all.size(), 6u);  // 0, 1, ..., 5 cm
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_NEAR(all[i][0], 0.01 * static_cast<double>(i), 1e-15);
    EXPECT_EQ(all[i][1], 0.0);
  }
  EXPECT_NEAR(r.last_point()[0], 0.05, 1e-15);
  EXPECT_THROW(r.push(Eigen::Vector3d(NAN, 0, 0), out), InvalidInput);
  EXPECT_THROW(OnlineResampler(0.0), InvalidInput);
}

TEST(LiveTick, OneLongSegmentCrossesSeveralSpheres) {
  OnlineResampler r(0.01);
  std::vector<Eigen::Vector3d> out;
  r.push(Eigen::Vector3d(0, 0, 0), out);
  r.push(Eigen::Vector3d(0, 0.035, 0), out);  // one step of 3.5 R
  ASSERT_EQ(out.size(), 3u);
  EXPECT_NEAR(out[2][1], 0.03, 1e-15);
}

TEST(LiveTick, ForwardEqualsTheSumOverAllStatePaths) {
  Toy toy;
  ModelBank bank = toy.bank();
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-0.01, 0.03);
  for (int T = 1; T <= 4; ++T) {
    std::vector<Eigen::Vector3d> x;
    std::vector<std::vector<double>> logb;
    for (int t = 0; t < T; ++t) {
      x.emplace_back(u(gen), u(gen), u(gen) * 0.3);
      logb.emplace_back(4);
      bank.log_emission(x.back(), logb.back().data());
    }
    double out[2];
    bank.forward(logb, T, out);
    for (int k = 0; k < 2; ++k) EXPECT_NEAR(out[k], toy.brute(k, x), 1e-9 * std::abs(out[k]) + 1e-9) << T;
  }
}

TEST(LiveTick, WindowedMeanIsTheAverageOverSlidingWindows) {
  Toy toy;
  WindowedForward wf(toy.bank(), 2);
  EXPECT_TRUE(std::isinf(wf.mean_loglik()[0]));
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 6; ++i) pts.emplace_back(0.004 * i, 0.002 * i, 0.0);
  for (const auto& p : pts) wf.push(p);
  ASSERT_EQ(wf.n_windows(), 5);
  for (int k = 0; k < 2; ++k) {
    double mean = 0.0;
    for (int i = 0; i + 1 < 6; ++i) mean += toy.brute(k, {pts[i], pts[i + 1]}) / 5.0;
    EXPECT_NEAR(wf.mean_loglik()[k], mean, 1e-9 * std::abs(mean));
  }
  wf.reset();
  EXPECT_EQ(wf.n_windows(), 0);
  EXPECT_THROW(WindowedForward(toy.bank(), 0), InvalidInput);
}

TEST(LiveTick, ClosestSetpoint) {
  Eigen::MatrixXd sp(4, 3);
  sp << 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0;
  auto [i, d] = closest_setpoint(sp, Eigen::Vector3d(1.9, 0.3, 0));
  EXPECT_EQ(i, 2);
  EXPECT_NEAR(d, 0.01 + 0.09, 1e-15);
  EXPECT_THROW(closest_setpoint(Eigen::MatrixXd(0, 3), Eigen::Vector3d::Zero()), InvalidInput);
}

TEST(LiveTick, ProportionalForce) {
  Eigen::MatrixXd sp(3, 3);
  sp << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  // Closest is (1, 0, 0); K (s* - x) = 10 (0.1, -0.2, 0) = (1, -2, 0), |F| = sqrt(5).
  auto [i, f] = proportional_force(sp, Eigen::Vector3d(0.9, 0.2, 0), 10.0, 100.0);
  EXPECT_EQ(i, 1);
  EXPECT_NEAR(f[0], 1.0, 1e-12);
  EXPECT_NEAR(f[1], -2.0, 1e-12);
  EXPECT_EQ(f[2], 0.0);
  // Saturated at 1 N: the same direction, unit length.
  auto [j, g] = proportional_force(sp, Eigen::Vector3d(0.9, 0.2, 0), 10.0, 1.0);
  EXPECT_EQ(j, 1);
  EXPECT_NEAR(g.norm(), 1.0, 1e-12);
  EXPECT_NEAR(g[0], 1.0 / std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(g[1], -2.0 / std::sqrt(5.0), 1e-12);
  EXPECT_THROW(proportional_force(sp, Eigen::Vector3d(NAN, 0, 0), 10.0, 1.0), InvalidInput);
  EXPECT_THROW(proportional_force(Eigen::MatrixXd(0, 3), Eigen::Vector3d::Zero(), 10.0, 1.0), InvalidInput);
}
