#include "skilltransfer/kinematics/trocar.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace skilltransfer::kinematics {

const char* status_name(TrocarStatus s) {
  switch (s) {
    case TrocarStatus::ok: return "ok";
    case TrocarStatus::depth_below_min: return "depth_below_min";
    case TrocarStatus::depth_above_max: return "depth_above_max";
    case TrocarStatus::yaw_limit: return "yaw_limit";
    case TrocarStatus::pitch_limit: return "pitch_limit";
    case TrocarStatus::non_finite: return "non_finite";
  }
  return "unknown";
}

Trocar::Trocar(const Eigen::Vector3d& fulcrum, const Eigen::Matrix3d& R_world_trocar,
               TrocarLimits limits)
    : fulcrum_(fulcrum), R_wt_(R_world_trocar), limits_(limits) {
  if (!fulcrum_.allFinite()) throw InvalidInput("trocar fulcrum has a non-finite entry");
  if (!R_wt_.allFinite()) throw InvalidInput("trocar R_world_trocar has a non-finite entry");
  const double orth = (R_wt_.transpose() * R_wt_ - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-9 || R_wt_.determinant() < 0)
    throw InvalidInput("trocar R_world_trocar must be a rotation matrix, |R^T R - I| = " +
                       std::to_string(orth) + ", det = " + std::to_string(R_wt_.determinant()));
  const auto& L = limits_;
  if (!(std::isfinite(L.depth_min) && std::isfinite(L.depth_max) && std::isfinite(L.yaw_max) &&
        std::isfinite(L.pitch_max)))
    throw InvalidInput("trocar limits must be finite");
  if (!(L.depth_min >= 0.0 && L.depth_max > L.depth_min))
    throw InvalidInput("trocar limits need 0 <= depth_min < depth_max, got depth_min = " +
                       std::to_string(L.depth_min) + ", depth_max = " + std::to_string(L.depth_max));
  if (!(L.yaw_max > 0.0 && L.yaw_max <= M_PI))
    throw InvalidInput("trocar limit yaw_max must be in (0, pi], got " + std::to_string(L.yaw_max));
  // cos(pitch) must stay positive for yaw to be defined by the closed form.
  if (!(L.pitch_max > 0.0 && L.pitch_max < M_PI / 2))
    throw InvalidInput("trocar limit pitch_max must be in (0, pi/2), got " +
                       std::to_string(L.pitch_max));
}

TrocarStatus Trocar::check(const TrocarJoints& q) const {
  if (!(std::isfinite(q.yaw) && std::isfinite(q.pitch) && std::isfinite(q.depth) &&
        std::isfinite(q.roll)))
    return TrocarStatus::non_finite;
  if (q.depth < limits_.depth_min) return TrocarStatus::depth_below_min;
  if (q.depth > limits_.depth_max) return TrocarStatus::depth_above_max;
  if (std::abs(q.yaw) > limits_.yaw_max) return TrocarStatus::yaw_limit;
  if (std::abs(q.pitch) > limits_.pitch_max) return TrocarStatus::pitch_limit;
  return TrocarStatus::ok;
}

TrocarStatus Trocar::inverse_status(const Eigen::Vector3d& tip, double roll,
                                    TrocarJoints& out) const {
  if (!tip.allFinite() || !std::isfinite(roll)) return TrocarStatus::non_finite;
  const Eigen::Vector3d v = R_wt_.transpose() * (tip - fulcrum_);
  const double depth = v.norm();
  out.depth = depth;
  out.roll = roll;
  if (depth == 0.0) {
    out.yaw = out.pitch = 0.0;
    return TrocarStatus::depth_below_min;
  }
  const Eigen::Vector3d d = v / depth;
  // d_t = (sin(yaw) cos(pitch), -sin(pitch), -cos(yaw) cos(pitch)), cos(pitch) >= 0.
  out.pitch = std::asin(std::clamp(-d.y(), -1.0, 1.0));
  out.yaw = std::atan2(d.x(), -d.z());
  return check(out);
}

std::string Trocar::describe(TrocarStatus s, const TrocarJoints& q,
                             const Eigen::Vector3d& tip) const {
  std::ostringstream m;
  m.precision(6);
  m << "tip target (" << tip.x() << ", " << tip.y() << ", " << tip.z()
    << ") m is unreachable through the trocar at (" << fulcrum_.x() << ", " << fulcrum_.y()
    << ", " << fulcrum_.z() << "): ";
  switch (s) {
    case TrocarStatus::depth_below_min:
      m << "insertion depth " << q.depth << " m < depth_min " << limits_.depth_min << " m";
      break;
    case TrocarStatus::depth_above_max:
      m << "insertion depth " << q.depth << " m > depth_max " << limits_.depth_max << " m";
      break;
    case TrocarStatus::yaw_limit:
      m << "|yaw| " << std::abs(q.yaw) << " rad > yaw_max " << limits_.yaw_max << " rad";
      break;
    case TrocarStatus::pitch_limit:
      m << "|pitch| " << std::abs(q.pitch) << " rad > pitch_max " << limits_.pitch_max << " rad";
      break;
    case TrocarStatus::non_finite: m << "non-finite target or roll"; break;
    case TrocarStatus::ok: m << "ok"; break;
  }
  return m.str();
}

TrocarJoints Trocar::inverse(const Eigen::Vector3d& tip, double roll) const {
  TrocarJoints q;
  const TrocarStatus s = inverse_status(tip, roll, q);
  if (s == TrocarStatus::non_finite)
    throw InvalidInput("trocar inverse: tip target or roll is non-finite");
  if (s != TrocarStatus::ok) throw TrocarLimitError(describe(s, q, tip));
  return q;
}

Eigen::Vector3d Trocar::shaft_direction(double yaw, double pitch) const {
  const double s1 = std::sin(yaw), c1 = std::cos(yaw), s2 = std::sin(pitch), c2 = std::cos(pitch);
  return R_wt_ * Eigen::Vector3d(s1 * c2, -s2, -c1 * c2);
}

Eigen::Vector3d Trocar::forward_position(const TrocarJoints& q) const {
  return fulcrum_ + q.depth * shaft_direction(q.yaw, q.pitch);
}

Eigen::Matrix4d Trocar::forward(const TrocarJoints& q) const {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  const Eigen::Matrix3d R_t_inst =
      (AngleAxisd(-q.yaw, Vector3d::UnitY()) * AngleAxisd(-q.pitch, Vector3d::UnitX()) *
       AngleAxisd(M_PI, Vector3d::UnitX()) * AngleAxisd(q.roll, Vector3d::UnitZ()))
          .toRotationMatrix();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_wt_ * R_t_inst;
  T.topRightCorner<3, 1>() = forward_position(q);
  return T;
}

Eigen::Matrix<double, 6, 4> Trocar::jacobian(const TrocarJoints& q) const {
  const double s1 = std::sin(q.yaw), c1 = std::cos(q.yaw), s2 = std::sin(q.pitch),
               c2 = std::cos(q.pitch);
  const Eigen::Vector3d d(s1 * c2, -s2, -c1 * c2);
  const Eigen::Vector3d dd_yaw(c1 * c2, 0.0, s1 * c2);
  const Eigen::Vector3d dd_pitch(-s1 * s2, -c2, c1 * s2);
  // Rotation axes (trocar frame): yaw about -y, pitch about Ry(-yaw)(-x), roll about d.
  const Eigen::Vector3d w_yaw(0.0, -1.0, 0.0);
  const Eigen::Vector3d w_pitch(-c1, 0.0, -s1);
  Eigen::Matrix<double, 6, 4> J = Eigen::Matrix<double, 6, 4>::Zero();
  J.block<3, 1>(0, 0) = R_wt_ * (q.depth * dd_yaw);
  J.block<3, 1>(0, 1) = R_wt_ * (q.depth * dd_pitch);
  J.block<3, 1>(0, 2) = R_wt_ * d;
  J.block<3, 1>(3, 0) = R_wt_ * w_yaw;
  J.block<3, 1>(3, 1) = R_wt_ * w_pitch;
  J.block<3, 1>(3, 3) = R_wt_ * d;
  return J;
}

double Trocar::line_distance(const Eigen::Vector3d& fulcrum, const Eigen::Vector3d& point,
                             const Eigen::Vector3d& direction) {
  const double n = direction.norm();
  if (!(n > 0.0)) throw InvalidInput("line_distance: direction must be non-zero");
  return (fulcrum - point).cross(direction / n).norm();
}

void Trocar::inverse_batch(const Eigen::Ref<const RowMatrixX3d>& tips,
                           const Eigen::Ref<const Eigen::VectorXd>& roll,
                           Eigen::Ref<RowMatrixX4d> joints, Eigen::Ref<RowMatrixX3d> directions,
                           Eigen::Ref<StatusVector> status) const {
  const Eigen::Index n = tips.rows();
  if (roll.size() != 0 && roll.size() != n)
    throw InvalidInput("trocar inverse_batch: roll must have 0 or " + std::to_string(n) +
                       " entries, got " + std::to_string(roll.size()));
  if (joints.rows() != n || directions.rows() != n || status.size() != n)
    throw InvalidInput("trocar inverse_batch: outputs must have " + std::to_string(n) + " rows");
  // Inline form of inverse_status(): this loop is the hot path of whole-trajectory IK.
  const Eigen::Matrix3d Rt = R_wt_.transpose();
  TrocarJoints q;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d w = tips.row(i).transpose() - fulcrum_;
    const double r = roll.size() ? roll[i] : 0.0;
    const Eigen::Vector3d v = Rt * w;  // same arithmetic as inverse_status(), bit for bit
    const double depth = v.norm();
    if (!std::isfinite(depth) || !std::isfinite(r) || depth == 0.0) {
      const TrocarStatus s = inverse_status(tips.row(i).transpose(), r, q);
      status[i] = static_cast<std::int8_t>(s);
      joints.row(i) << q.yaw, q.pitch, q.depth, q.roll;
      directions.row(i).setConstant(std::nan(""));
      continue;
    }
    const Eigen::Vector3d d = v / depth;
    q.depth = depth;
    q.roll = r;
    q.pitch = std::asin(std::clamp(-d.y(), -1.0, 1.0));
    q.yaw = std::atan2(d.x(), -d.z());
    status[i] = static_cast<std::int8_t>(check(q));
    joints.row(i) << q.yaw, q.pitch, q.depth, q.roll;
    directions.row(i) = (w / depth).transpose();
  }
}

void Trocar::forward_batch(const Eigen::Ref<const RowMatrixX4d>& joints,
                           Eigen::Ref<RowMatrixX3d> tips,
                           Eigen::Ref<RowMatrixX3d> directions) const {
  const Eigen::Index n = joints.rows();
  if (tips.rows() != n || directions.rows() != n)
    throw InvalidInput("trocar forward_batch: outputs must have " + std::to_string(n) + " rows");
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d d = shaft_direction(joints(i, 0), joints(i, 1));
    directions.row(i) = d.transpose();
    tips.row(i) = (fulcrum_ + joints(i, 2) * d).transpose();
  }
}

}  // namespace skilltransfer::kinematics
