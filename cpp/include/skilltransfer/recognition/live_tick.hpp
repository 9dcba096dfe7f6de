#pragma once
/// \file live_tick.hpp
/// The numeric hot path of one haptic guidance tick (CHMM paper, Algorithm 1, eqs. 10-14):
/// online equidistant resampling, the windowed log-space Forward algorithm over a bank of
/// position CHMMs (every primitive of every stored task) and the closest setpoint.
///
/// These are twins of the Python reference in ``skilltransfer.recognition`` (``_resample.py``,
/// ``_forward.py``): the same formulas in the same order, so that both paths agree to round-off
/// (the Python tests hold them to 1e-12). The decision logic (the search / identify / guidance
/// state machine) stays in Python; it only calls these objects. Written here rather than in
/// numpy because a 1 kHz haptic loop leaves < 100 us per tick and numpy's per-call overhead on
/// 3-vectors dominates that budget.
#include <Eigen/Core>
#include <utility>
#include <vector>

#include "skilltransfer/errors.hpp"

namespace skilltransfer::recognition {

/// Largest s in [0, 1] with |a + s (b - a) - c|^2 = r2, or -1 when the segment a->b does not
/// leave the sphere about c (ray-sphere intersection, the root in the direction of motion).
double exit_parameter(const Eigen::Vector3d& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      double r2);

/// Algorithm 1 fed one sample at a time.
class OnlineResampler {
 public:
  /// \throws InvalidInput unless radius_m is finite and > 0.
  explicit OnlineResampler(double radius_m);
  /// Forget the stream: the next sample starts a new trajectory.
  void reset();
  /// Feed one sample; appends the resampled points it completes to ``out`` (cleared first).
  /// The very first sample is itself the first resampled point.
  /// \throws InvalidInput on a non-finite sample.
  void push(const Eigen::Vector3d& position, std::vector<Eigen::Vector3d>& out);
  bool has_point() const { return started_; }
  /// The latest resampled point (the current sphere centre); only valid when has_point().
  const Eigen::Vector3d& last_point() const { return centre_; }
  double radius_m() const { return radius_; }

 private:
  double radius_, r2_;
  bool started_ = false;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_ = Eigen::Vector3d::Zero();
};

/// K position CHMMs of N states each, stacked. Emissions use the monomial form
/// log b_s(x) = coef_s . (x_i x_j for i <= j, x_0, x_1, x_2, 1) (the quadratic form of the
/// Gaussian expanded once at construction), exactly as ``ModelBank.log_emission``.
class ModelBank {
 public:
  /// \param coef (K N, 10) monomial coefficients  \param log_start (K, N) log start weights
  /// \param transmat (K, N N) row-major transition matrices (a_ij at [k, i N + j])
  /// \throws InvalidInput on inconsistent shapes.
  ModelBank(const Eigen::Ref<const Eigen::MatrixXd>& coef, const Eigen::Ref<const Eigen::MatrixXd>& log_start,
            const Eigen::Ref<const Eigen::MatrixXd>& transmat);
  int n_models() const { return k_; }
  int n_states() const { return n_; }
  /// log b of every state of every model for one point: out[k N + i].
  void log_emission(const Eigen::Vector3d& x, double* out) const;
  /// log P(window | model k) from emissions logb[t][k N + i], t < T (occupancy start).
  void forward(const std::vector<std::vector<double>>& logb, int T, double* out) const;

 private:
  int k_, n_;
  Eigen::Matrix<double, Eigen::Dynamic, 10, Eigen::RowMajor> coef_;
  std::vector<double> log_start_, a_, log_a_, base2_;  // base2 = log_start_i + log a_ij
  mutable std::vector<double> alpha_, next_;
};

/// Eqs. (10)-(11) on a stream of resampled points, the state of ``WindowedForward``.
class WindowedForward {
 public:
  /// \throws InvalidInput if window < 1.
  WindowedForward(ModelBank bank, int window);
  /// A new partial segment: empty window, empty average.
  void reset();
  /// Add one resampled point; true when it completed a window (scores updated).
  bool push(const Eigen::Vector3d& point);
  int n_windows() const { return q_; }
  int window() const { return w_; }
  const ModelBank& bank() const { return bank_; }
  /// Eq. (10): mean windowed log-likelihood per model (-inf before the first window).
  Eigen::VectorXd mean_loglik() const;
  /// The latest window's log-likelihood per model (-inf before the first window).
  const Eigen::VectorXd& last() const { return last_; }

 private:
  ModelBank bank_;
  int w_, count_ = 0, q_ = 0;
  std::vector<std::vector<double>> logb_;
  Eigen::VectorXd sum_, last_;
};

/// Row-major, as numpy hands the setpoints over (no copy through the binding).
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Eqs. (12)-(14): index of the setpoint closest to x (the first on ties) and its squared
/// distance. \param setpoints (m, 3), m >= 1. \throws InvalidInput when empty or not 3 columns.
std::pair<int, double> closest_setpoint(const Eigen::Ref<const RowMatrixXd>& setpoints,
                                        const Eigen::Vector3d& x);

/// Eqs. (12)-(14) with the proportional law, in one call per tick: the closest setpoint s* (as
/// closest_setpoint) and F = stiffness (s* - x), scaled down to max_force when longer.
/// One call instead of a search plus four numpy operations on a 3-vector: the Python law spent
/// more on those than on the search. \throws InvalidInput as closest_setpoint, or when x is
/// not finite.
std::pair<int, Eigen::Vector3d> proportional_force(const Eigen::Ref<const RowMatrixXd>& setpoints,
                                                   const Eigen::Vector3d& x, double stiffness,
                                                   double max_force);

}  // namespace skilltransfer::recognition
