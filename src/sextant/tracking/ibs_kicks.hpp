#pragma once
// Intrabeam scattering applied between turns (docs/theory.md, "Intrabeam scattering"):
// after every turn, at s = 0, each plane whose IBS rate heats gets a Gaussian kick per
// particle whose variance grows that plane's emittance (or sigma_delta^2) at its rate, and
// each plane whose rate cools gets its betatron (or momentum) deviation scaled down by the
// factor that shrinks the emittance at its rate. The momentum kicks at s = 0 also heat x
// through the dispersion there (H(0) Delta delta^2 / 2 per kick); the x kick or damping
// makes up the rest of the x rate. The rates follow the bunch: a model of it (its
// emittances and momentum spread, advanced every turn at the rates) recomputes them
// (physics/ibs.hpp) whenever it has changed by IbsModel::recompute since they were last
// computed; the model is in the checkpoints. Random numbers: counter-based, keyed by
// (seed, particle, turn).
#include <cstdint>

#include "sextant/physics/ibs.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

struct IbsKickSettings {
  IbsRates rates;            // 1/s
  double coulomb_log = 0;
  double bunch_length = 0;   // m, the rates' rms bunch length
  // Per turn, at s = 0: the rms kicks of px, py, ptau (0: none) and the factors scaling
  // the betatron x, px / y, py deviations and delta (1: none; < 1 where the rate cools).
  double kick_x = 0, kick_y = 0, kick_ptau = 0;
  double damp_x = 1, damp_y = 1, damp_delta = 1;
  // The betatron deviations are taken about the closed orbit at s = 0 (dispersion D, D'
  // times delta, delta = ptau / beta0 to first order).
  double x_co = 0, px_co = 0, y_co = 0, py_co = 0, dx = 0, dpx = 0, beta0 = 1;
  uint64_t seed = 1;
};

/// The per-turn kicks and damping factors that give `rates` for a beam of emittances
/// eps_x, eps_y and momentum spread sigma_delta at the optics t of s = 0, one turn
/// lasting t_rev; `bunched`: the momentum kick's variance is shared with the bunch length
/// by the synchrotron motion (twice the variance for the same sigma_delta^2 rate).
IbsKickSettings ibs_kicks(const IbsRates& rates, const IbsPoint& t, double eps_x, double eps_y,
                          double sigma_delta, double beta0, double t_rev, bool bunched);

/// What the rates are computed from as the bunch evolves: the ring's optics, the bunch
/// at injection, the Coulomb logarithm (fixed, or 0: recomputed from the bunch each time).
struct IbsModel {
  IbsLattice lattice;
  IbsBeam beam;
  double coulomb_log = 0;
  double t_rev = 0;
  bool bunched = true;
  double recompute = 0.01;  // relative change of eps_x, eps_y or sigma_delta^2 that recomputes the rates
  uint64_t seed = 1;
};

class IbsKicks : public Observer {
 public:
  /// Rates held at s.rates (the kicks' own tests).
  explicit IbsKicks(const IbsKickSettings& s) : s_(s), initial_(s) {}
  /// Rates that follow the bunch model m (the run's).
  explicit IbsKicks(const IbsModel& m);
  void turn(TurnContext& ctx) override;
  void transfer(Archive& a) override;
  const IbsKickSettings& settings() const { return s_; }
  /// The rates and the bunch at injection (summary.json's ibs_rate_*), and the model's
  /// bunch now and how often it recomputed the rates.
  const IbsKickSettings& initial() const { return initial_; }
  const IbsBeam& bunch() const { return now_; }
  int64_t recomputations() const { return recomputations_; }
  /// Advances the model one turn (and recomputes the rates when it has moved enough).
  void advance();
  /// The model's bunch `turns` turns from now (in chunks over which no rate moves it by
  /// more than a tenth of the threshold), this observer unchanged.
  IbsBeam predict(int64_t turns) const;

 private:
  void compute();
  void follow();  // recompute the rates if the bunch has moved enough since
  IbsKickSettings s_, initial_;
  bool model_ = false;
  IbsModel m_;
  IbsBeam now_, ref_;  // the bunch now, and where the rates were last computed
  int64_t recomputations_ = 0;
};
}  // namespace sextant
