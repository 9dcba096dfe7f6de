#include "skilltransfer/kinematics/hexa.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <random>

using namespace skilltransfer::kinematics;
using skilltransfer::InvalidInput;

namespace {

Eigen::Matrix4d pose(const Eigen::Vector3d& x, const Eigen::Vector3d& rpy) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topRightCorner<3, 1>() = x;
  return T;
}

double rot_error(const Eigen::Matrix4d& A, const Eigen::Matrix4d& B) {
  const Eigen::Matrix3d dR = A.topLeftCorner<3, 3>().transpose() * B.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(dR).angle();
}

/// Random pose in a box about home: +-4 cm, +-3 cm in z, +-12 deg about each axis.
Eigen::Matrix4d random_pose(std::mt19937& rng, const Hexa& h) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d x = h.home().topRightCorner<3, 1>() +
                            Eigen::Vector3d(0.04 * u(rng), 0.04 * u(rng), 0.03 * u(rng));
  const double a = 12.0 * M_PI / 180.0;
  return pose(x, Eigen::Vector3d(a * u(rng), a * u(rng), a * u(rng)));
}

/// Closed-form IK without throwing: false when a leg cannot reach T.
bool reachable(const Hexa& h, const Eigen::Matrix4d& T, Vector6d& th) {
  int leg;
  double slack;
  return h.inverse(T, th, leg, slack);
}

}  // namespace

TEST(Hexa, StandardGeometryHomeHasEqualCranks) {
  const Hexa h;
  const Vector6d th = h.inverse(h.home());
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(th[i], 0.5, 1e-12) << "leg " << i;
  const auto [rc, serial] = h.conditioning(h.home());
  EXPECT_GT(rc, 1e-2);
  EXPECT_GT(serial, 0.1);
}

TEST(Hexa, InverseSatisfiesRodClosure) {
  // Independent of the IK algebra: the rod joining the crank tip and the platform joint must have
  // exactly rod_length.
  std::mt19937 rng(3);
  const Hexa h;
  for (int n = 0; n < 500; ++n) {
    const Eigen::Matrix4d T = random_pose(rng, h);
    Vector6d th;
    if (!reachable(h, T, th)) continue;
    for (int i = 0; i < 6; ++i) {
      const Eigen::Vector3d S = T.topLeftCorner<3, 3>() * h.platform_joint(i) + T.topRightCorner<3, 1>();
      EXPECT_NEAR((S - h.crank_tip(i, th[i])).norm(), h.geometry().rod_length, 1e-13);
    }
  }
}

TEST(Hexa, JacobianMatchesFiniteDifferencesOfInverse) {
  std::mt19937 rng(5);
  const Hexa h;
  for (int n = 0; n < 50; ++n) {
    const Eigen::Matrix4d T = random_pose(rng, h);
    Matrix6d J;
    try {
      J = h.jacobian(T);
    } catch (const std::exception&) {
      continue;
    }
    // d theta / d twist by central differences; must be the inverse of J.
    Matrix6d Jinv_fd;
    const double eps = 1e-6;
    for (int c = 0; c < 6; ++c) {
      Vector6d xi = Vector6d::Zero();
      xi[c] = eps;
      auto moved = [&](double s) {
        Eigen::Matrix4d M = T;
        const Eigen::Vector3d w = s * xi.tail<3>();
        if (w.norm() > 0)
          M.topLeftCorner<3, 3>() = Eigen::AngleAxisd(w.norm(), w.normalized()) * T.topLeftCorner<3, 3>();
        M.topRightCorner<3, 1>() += s * xi.head<3>();
        return M;
      };
      Jinv_fd.col(c) = (h.inverse(moved(1.0)) - h.inverse(moved(-1.0))) / (2 * eps);
    }
    EXPECT_LT((J * Jinv_fd - Matrix6d::Identity()).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(Hexa, ForwardInverseRoundTripOnThousandsOfPoses) {
  std::mt19937 rng(7);
  const Hexa h;
  int solved = 0, cold_max = 0, warm_max = 0;
  long cold_sum = 0, warm_sum = 0;
  double worst_x = 0, worst_r = 0;
  for (int n = 0; n < 3000; ++n) {
    const Eigen::Matrix4d T = random_pose(rng, h);
    Vector6d th;
    if (!reachable(h, T, th)) continue;
    if (h.conditioning(T).first < 1e-4) continue;
    // Cold start from home, and warm start from a pose 1 mm / 0.5 deg away (a 50 Hz neighbour).
    const HexaSolution cold = h.forward(th, h.home());
    Eigen::Matrix4d near = T;
    near.topRightCorner<3, 1>() += Eigen::Vector3d(1e-3, -0.6e-3, 0.4e-3);
    near.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d(1, 1, 0).normalized()) *
                                 near.topLeftCorner<3, 3>();
    const HexaSolution warm = h.forward(th, near);
    for (const auto* s : {&cold, &warm}) {
      worst_x = std::max(worst_x, (s->T.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm());
      worst_r = std::max(worst_r, rot_error(s->T, T));
      EXPECT_LT(s->residual, 1e-12);
    }
    cold_max = std::max(cold_max, cold.iterations);
    warm_max = std::max(warm_max, warm.iterations);
    cold_sum += cold.iterations;
    warm_sum += warm.iterations;
    ++solved;
  }
  std::cout << "[hexa] round trip on " << solved << " poses: max position error " << worst_x
            << " m, max orientation error " << worst_r << " rad; iterations cold mean "
            << double(cold_sum) / solved << " max " << cold_max << ", warm mean "
            << double(warm_sum) / solved << " max " << warm_max << "\n";
  EXPECT_GT(solved, 2000);
  EXPECT_LT(worst_x, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
  EXPECT_LE(warm_max, 5);
  EXPECT_LE(cold_max, 12);
}

TEST(Hexa, BatchWarmStartsAlongATrajectory) {
  const Hexa h;
  const int n = 200;  // 4 s at 50 Hz: a 3 cm circle with a 10 deg twist oscillation
  Eigen::Matrix<double, Eigen::Dynamic, 16, Eigen::RowMajor> poses(n, 16), out(n, 16);
  for (int j = 0; j < n; ++j) {
    const double t = j / 50.0;
    const Eigen::Vector3d x = h.home().topRightCorner<3, 1>() +
                              0.03 * Eigen::Vector3d(std::cos(t), std::sin(t), 0.3 * std::sin(2 * t));
    const Eigen::Matrix4d T = pose(x, Eigen::Vector3d(0, 0, 0.17 * std::sin(5 * t)));
    Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(poses.row(j).data()) = T;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> theta(n, 6);
  h.inverse_batch(poses, theta);
  Eigen::VectorXi it(n);
  h.forward_batch(theta, h.home(), HexaSolveOptions{}, out, it);
  EXPECT_LT((out - poses).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LE(it.tail(n - 1).maxCoeff(), 4);
}

TEST(Hexa, UnreachablePoseNamesTheLeg) {
  const Hexa h;
  Eigen::Matrix4d T = h.home();
  T(0, 3) += 0.25;  // far out along +x: the legs on the far side cannot stretch
  try {
    h.inverse(T);
    FAIL() << "expected HexaUnreachable";
  } catch (const HexaUnreachable& e) {
    EXPECT_GE(e.leg, 0);
    EXPECT_LE(e.leg, 5);
    EXPECT_NE(std::string(e.what()).find("leg " + std::to_string(e.leg)), std::string::npos);
  }
}

TEST(Hexa, DegeneratePlatformIsSingularNotSolved) {
  // All rods meet in one point: the platform can spin about it freely, rank(A) = 3.
  HexaGeometry g = HexaGeometry::standard();
  g.platform_radius = 0.0;
  const Hexa h(g);
  const Vector6d th = h.inverse(h.home());
  try {
    h.forward(th, h.home());
    FAIL() << "expected HexaNotConverged";
  } catch (const HexaNotConverged& e) {
    EXPECT_EQ(e.reason, HexaFailure::singular);
  }
}

TEST(Hexa, ParallelSingularityFoundByBisectionIsRefused) {
  // Tilt the platform about x until det(A) changes sign (near 0.85 rad for the standard
  // geometry), bisect to the singular pose, and check that forward kinematics there raises
  // instead of returning a pose.
  const Hexa h;
  // det of the closure matrix rows (n_i, r_i x n_i), built here from the geometry.
  auto det_at = [&](double psi) {
    const Eigen::Matrix4d T = pose(h.home().topRightCorner<3, 1>(), Eigen::Vector3d(psi, 0, 0));
    const Vector6d th = h.inverse(T);
    Matrix6d A;
    for (int i = 0; i < 6; ++i) {
      const Eigen::Vector3d r = T.topLeftCorner<3, 3>() * h.platform_joint(i);
      const Eigen::Vector3d n = T.topRightCorner<3, 1>() + r - h.crank_tip(i, th[i]);
      A.block<1, 3>(i, 0) = n.transpose();
      A.block<1, 3>(i, 3) = r.cross(n).transpose();
    }
    return A.determinant();
  };
  double lo = 0.0, hi = lo;
  const double d0 = det_at(lo);
  bool found = false;
  for (double psi = 0.02; psi < 1.4; psi += 0.02) {
    Eigen::Matrix4d T = pose(h.home().topRightCorner<3, 1>(), Eigen::Vector3d(psi, 0, 0));
    Vector6d th;
    if (!reachable(h, T, th)) break;
    if ((det_at(psi) > 0) != (d0 > 0)) {
      hi = psi;
      found = true;
      break;
    }
    lo = psi;
  }
  ASSERT_TRUE(found) << "no parallel singularity about x inside the workspace";
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    ((det_at(mid) > 0) == (d0 > 0) ? lo : hi) = mid;
  }
  const Eigen::Matrix4d Ts = pose(h.home().topRightCorner<3, 1>(), Eigen::Vector3d(hi, 0, 0));
  EXPECT_LT(h.conditioning(Ts).first, 1e-6);
  const Vector6d th = h.inverse(Ts);
  const Eigen::Matrix4d seed = pose(h.home().topRightCorner<3, 1>(), Eigen::Vector3d(hi - 0.05, 0, 0));
  try {
    const HexaSolution s = h.forward(th, seed);
    ADD_FAILURE() << "returned a pose at the singularity: it " << s.iterations << " res " << s.residual
                  << " rc " << h.conditioning(s.T).first << " dist " << (s.T - Ts).norm() << " hi " << hi;
  } catch (const HexaNotConverged& e) {
    EXPECT_EQ(e.reason, HexaFailure::singular) << e.what();
  }
}

TEST(Hexa, IterationLimitCarriesTheResidual) {
  const Hexa h;
  const Eigen::Matrix4d T = pose(h.home().topRightCorner<3, 1>() + Eigen::Vector3d(0.03, 0, 0.02),
                                 Eigen::Vector3d(0.1, -0.1, 0.2));
  const Vector6d th = h.inverse(T);
  HexaSolveOptions o;
  o.max_iter = 1;
  try {
    h.forward(th, h.home(), o);
    FAIL() << "expected HexaNotConverged";
  } catch (const HexaNotConverged& e) {
    EXPECT_EQ(e.reason, HexaFailure::max_iterations);
    EXPECT_GT(e.residual, 1e-6);
    EXPECT_EQ(e.iterations, 1);
  }
}

TEST(Hexa, InvalidGeometryNamesTheField) {
  HexaGeometry g = HexaGeometry::standard();
  g.rod_length = -1.0;
  try {
    Hexa h(g);
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("rod_length"), std::string::npos);
  }
}
