#include "skilltransfer/recognition/live_tick.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace skilltransfer::recognition {

namespace {
constexpr double kNegInf = -std::numeric_limits<double>::infinity();
}

double exit_parameter(const Eigen::Vector3d& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      double r2) {
  // Term by term as _exit_parameter_f in _resample.py (same rounding).
  const double d0 = b[0] - a[0], d1 = b[1] - a[1], d2 = b[2] - a[2];
  const double f0 = a[0] - c[0], f1 = a[1] - c[1], f2 = a[2] - c[2];
  const double qa = d0 * d0 + d1 * d1 + d2 * d2;
  if (qa <= 0.0) return -1.0;
  const double qb = d0 * f0 + d1 * f1 + d2 * f2;
  const double qc = f0 * f0 + f1 * f1 + f2 * f2 - r2;
  const double disc = qb * qb - qa * qc;
  if (disc < 0.0) return -1.0;
  const double s = (-qb + std::sqrt(disc)) / qa;
  return (s >= 0.0 && s <= 1.0) ? s : -1.0;
}

OnlineResampler::OnlineResampler(double radius_m) : radius_(radius_m), r2_(radius_m * radius_m) {
  if (!(std::isfinite(radius_m) && radius_m > 0.0))
    throw InvalidInput("radius_m: must be a finite number > 0, got " + std::to_string(radius_m));
}

void OnlineResampler::reset() { started_ = false; }

void OnlineResampler::push(const Eigen::Vector3d& b, std::vector<Eigen::Vector3d>& out) {
  out.clear();
  if (!b.allFinite()) throw InvalidInput("position: expected 3 finite numbers");
  if (!started_) {
    started_ = true;
    centre_ = b;
    last_ = b;
    out.push_back(b);
    return;
  }
  Eigen::Vector3d a = last_, c = centre_;
  for (;;) {
    const double s = exit_parameter(c, a, b, r2_);
    if (s < 0.0) break;
    c = Eigen::Vector3d(a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]));
    out.push_back(c);
    a = c;
  }
  last_ = b;
  centre_ = c;
}

ModelBank::ModelBank(const Eigen::Ref<const Eigen::MatrixXd>& coef,
                     const Eigen::Ref<const Eigen::MatrixXd>& log_start,
                     const Eigen::Ref<const Eigen::MatrixXd>& transmat)
    : k_(static_cast<int>(log_start.rows())), n_(static_cast<int>(log_start.cols())) {
  if (k_ < 1 || n_ < 1) throw InvalidInput("log_start: expected shape (K >= 1, N >= 1)");
  if (coef.rows() != k_ * n_ || coef.cols() != 10)
    throw InvalidInput("coef: expected shape (K N, 10) = (" + std::to_string(k_ * n_) + ", 10), got (" +
                       std::to_string(coef.rows()) + ", " + std::to_string(coef.cols()) + ")");
  if (transmat.rows() != k_ || transmat.cols() != n_ * n_)
    throw InvalidInput("transmat: expected shape (K, N N) = (" + std::to_string(k_) + ", " +
                       std::to_string(n_ * n_) + ")");
  coef_ = coef;
  log_start_.resize(static_cast<size_t>(k_ * n_));
  a_.resize(static_cast<size_t>(k_ * n_ * n_));
  log_a_.resize(a_.size());
  base2_.resize(a_.size());
  for (int k = 0; k < k_; ++k) {
    for (int i = 0; i < n_; ++i) {
      log_start_[k * n_ + i] = log_start(k, i);
      for (int j = 0; j < n_; ++j) {
        const size_t idx = static_cast<size_t>((k * n_ + i) * n_ + j);
        a_[idx] = transmat(k, i * n_ + j);
        log_a_[idx] = std::log(a_[idx]);
        base2_[idx] = log_start(k, i) + log_a_[idx];
      }
    }
  }
  alpha_.resize(static_cast<size_t>(n_));
  next_.resize(static_cast<size_t>(n_));
}

void ModelBank::log_emission(const Eigen::Vector3d& x, double* out) const {
  const double phi[10] = {x[0] * x[0], x[0] * x[1], x[0] * x[2], x[1] * x[1], x[1] * x[2],
                          x[2] * x[2], x[0],        x[1],        x[2],        1.0};
  const int rows = k_ * n_;
  for (int s = 0; s < rows; ++s) {
    const double* c = coef_.data() + 10 * s;
    double acc = 0.0;
    for (int m = 0; m < 10; ++m) acc += c[m] * phi[m];
    out[s] = acc;
  }
}

void ModelBank::forward(const std::vector<std::vector<double>>& logb, int T, double* out) const {
  const int n = n_;
  for (int k = 0; k < k_; ++k) {
    if (T == 2) {
      // log sum_ij s_i b_i(x1) a_ij b_j(x2), maximum factored out (as ModelBank.forward).
      const double* b0 = logb[0].data() + k * n;
      const double* b1 = logb[1].data() + k * n;
      const double* base = base2_.data() + static_cast<size_t>(k * n * n);
      double m = kNegInf;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) m = std::fmax(m, base[i * n + j] + b0[i] + b1[j]);
      double acc = 0.0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) acc += std::exp(base[i * n + j] + b0[i] + b1[j] - m);
      out[k] = m + std::log(acc);
      continue;
    }
    const double* ls = log_start_.data() + k * n;
    const double* A = a_.data() + static_cast<size_t>(k * n * n);
    for (int i = 0; i < n; ++i) alpha_[i] = ls[i] + logb[0][k * n + i];
    for (int t = 1; t < T; ++t) {
      double m = kNegInf;
      for (int i = 0; i < n; ++i) m = std::fmax(m, alpha_[i]);
      for (int j = 0; j < n; ++j) {
        double p = 0.0;
        for (int i = 0; i < n; ++i) p += std::exp(alpha_[i] - m) * A[i * n + j];
        next_[j] = m + std::log(p) + logb[t][k * n + j];
      }
      alpha_.swap(next_);
    }
    double m = kNegInf;
    for (int i = 0; i < n; ++i) m = std::fmax(m, alpha_[i]);
    double acc = 0.0;
    for (int i = 0; i < n; ++i) acc += std::exp(alpha_[i] - m);
    out[k] = m + std::log(acc);
  }
}

WindowedForward::WindowedForward(ModelBank bank, int window) : bank_(std::move(bank)), w_(window) {
  if (window < 1) throw InvalidInput("window: must be >= 1, got " + std::to_string(window));
  logb_.assign(static_cast<size_t>(w_), std::vector<double>(static_cast<size_t>(bank_.n_models() * bank_.n_states())));
  sum_ = Eigen::VectorXd::Zero(bank_.n_models());
  last_ = Eigen::VectorXd::Constant(bank_.n_models(), kNegInf);
}

void WindowedForward::reset() {
  count_ = 0;
  q_ = 0;
  sum_.setZero();
  last_.setConstant(kNegInf);
}

bool WindowedForward::push(const Eigen::Vector3d& point) {
  if (count_ >= w_) {
    // Rotate the ring: the oldest row becomes the newest (no allocation).
    for (int t = 0; t + 1 < w_; ++t) logb_[t].swap(logb_[t + 1]);
    bank_.log_emission(point, logb_[w_ - 1].data());
  } else {
    bank_.log_emission(point, logb_[count_].data());
  }
  ++count_;
  if (count_ < w_) return false;
  bank_.forward(logb_, w_, last_.data());
  sum_ += last_;
  ++q_;
  return true;
}

Eigen::VectorXd WindowedForward::mean_loglik() const {
  if (q_ == 0) return Eigen::VectorXd::Constant(bank_.n_models(), kNegInf);
  return sum_ / static_cast<double>(q_);
}

std::pair<int, double> closest_setpoint(const Eigen::Ref<const RowMatrixXd>& sp, const Eigen::Vector3d& x) {
  if (sp.rows() < 1 || sp.cols() != 3)
    throw InvalidInput("setpoints: expected shape (m >= 1, 3), got (" + std::to_string(sp.rows()) + ", " +
                       std::to_string(sp.cols()) + ")");
  int best = 0;
  double bd = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < sp.rows(); ++i) {
    const double d0 = sp(i, 0) - x[0], d1 = sp(i, 1) - x[1], d2 = sp(i, 2) - x[2];
    const double d = d0 * d0 + d1 * d1 + d2 * d2;
    if (d < bd) {
      bd = d;
      best = static_cast<int>(i);
    }
  }
  return {best, bd};
}

std::pair<int, Eigen::Vector3d> proportional_force(const Eigen::Ref<const RowMatrixXd>& sp, const Eigen::Vector3d& x,
                                                   double stiffness, double max_force) {
  if (!x.allFinite()) throw InvalidInput("position: expected finite numbers");
  const int i = closest_setpoint(sp, x).first;
  // The same operations in the same order as the Python law: K (s* - x), |F| = sqrt(F.F).
  Eigen::Vector3d f(stiffness * (sp(i, 0) - x[0]), stiffness * (sp(i, 1) - x[1]), stiffness * (sp(i, 2) - x[2]));
  const double mag = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  if (mag > max_force) f *= max_force / mag;
  return {i, f};
}

}  // namespace skilltransfer::recognition
