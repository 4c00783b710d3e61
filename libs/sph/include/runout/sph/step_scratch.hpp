#pragma once
/// \file
/// The per-particle arrays a step of the solver computes and reads back between its phases
/// (solver.hpp), in one place, so that a reorder of the particles (at a list build, when the
/// terrain's walls are remade) cannot miss one: the sound speeds carry over from one step to
/// the next and are reordered; the others are made afresh by the pass that needs them, before
/// any read, and a reorder empties them.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "runout/material/constitutive_model.hpp"

namespace runout::sph {

struct StepScratch {
  std::vector<double> sound_speed;     ///< c per particle [m/s], from the constitutive update
  std::vector<double> volume;          ///< m / rho per particle [m^3], for the deformation pass and the push smoothing
  /// 1 / rho^2 (plain gradient) or 1 / rho (corrected) per particle, for the momentum pass.
  std::vector<double> density_weight;
  /// B = M^-T per particle (Bonet & Lok), when corrected, from the deformation pass; the
  /// momentum pass turns it into sigma B in place (72 B a particle less than a second array).
  std::vector<material::Matrix3> gradient_correction;
  std::vector<material::Matrix3> artificial_stress;  ///< R per particle (Gray, Monaghan & Swift 2001)
  /// (dW/dr)/r of each neighbour-list entry at the current positions, written by the
  /// deformation pass and read by the momentum pass and the push smoothing (float: 4 bytes an
  /// entry keep a particle under 1 KB; its rounding, 6e-8, is far below the discretisation
  /// error). By list entry, not by particle: made afresh after every list build.
  std::vector<float> pair_factor;

  /// Follows a reorder of the particles: entry i becomes old entry order[i] in what carries
  /// over (the sound speeds, if they were of `count` entries, the particles before the
  /// reorder; else they are stale and emptied), and what each pass makes afresh is emptied
  /// (its memory kept).
  void permute(const std::vector<std::uint32_t>& order, std::size_t count);
};

}  // namespace runout::sph
