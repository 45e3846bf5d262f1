#pragma once
// Beams as openPMD particle files: openPMD 2.0.0 (openPMD-standard, branch
// upcoming-2.0.0 at 754f595, 2024-02-27) with the BeamPhysics and SpeciesType
// extensions, in HDF5, group-based (/data/TURN/particles/SPECIES/).
//
// Records (lattice coordinates at the polarimeter, s = 0; docs/interchange.md):
//   position/{x,y,z}      m: x, y; z = 0 (the particles are at one s)
//   positionOffset/{x,y,z} 0
//   momentum/{x,y,z}      P_x, P_y, P_s, stored over p0 with unitSI = p0 in kg m/s
//   spin/{x,y,z}          the unit polarization vector (s_x outward, s_y up, s_s along the beam)
//   time                  t - t_ref = -tau/c (s): > 0 arrives after the reference particle
//   timeOffset            the reference time, turn x T_rev (s)
//   particleStatus        1 alive, 0 lost; weight 1; id 0..N-1
//   sextantCoordinates/{x,px,y,py,tau,ptau,delta}  sextant's canonical coordinates exactly,
//                         and the run's delta label of each particle
// Reading takes any file with position, momentum and spin; with sextantCoordinates the
// exact values are used after checking that the standard records agree (1e-12).
#include <cstdint>
#include <string>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/core/reference.hpp"
#include "sextant/diagnostics/beam_snapshots.hpp"

namespace sextant {

/// What a beam file says of itself beyond the particles.
struct OpenPmdMeta {
  /// Real particles per macro-particle: BeamPhysics' `weight` is each macro-particle's
  /// charge, this times the species' charge (C); `totalCharge` and `chargeLive` follow.
  double particles_per_macro = 1.0;
  /// The root's `author` ("": the login name, $USER or $LOGNAME, else "unknown").
  std::string author;
  /// openPMD's fileBased encoding: this file is one of a series named `file_format`
  /// ("beam_%T.h5"), each with one iteration; empty: groupBased, every iteration here.
  std::string file_format;
};

/// Writes the snapshots to `path` (atomically). `revolution_period` is written as dt.
/// Besides the records: the root's `author` and `date` (openPMD's format, local time),
/// one `particlePatches` patch per snapshot (all particles; the positions' bounding box),
/// `totalCharge` (every particle) and `chargeLive` (those not lost) on each species group.
void write_openpmd_beam(const std::string& path, const std::vector<BeamSnapshot>& snapshots, const Reference& ref,
                        double revolution_period, const std::string& lattice_name, const std::string& software_version,
                        const OpenPmdMeta& meta = {});

/// The particles of iteration `iteration` (-1: the last) of an openPMD file, in sextant's
/// coordinates for reference `ref`; `deltas` gets each particle's delta. InputError
/// naming the file and what is wrong: not openPMD, no such iteration, no species of
/// `ref`'s kind, missing records, a lost particle, a spin that is not a unit vector,
/// records that disagree, a unitSI that is not one number, HDF5 links to other files.
/// `count`: the particle count the caller expects (beam.particles), checked before any
/// record is read; 0: any count up to `max_count` (a constant record's `shape: [1e8]`
/// allocated every record before the count was seen).
/// Any basePath openPMD allows: "/data/%T/" or another with %T (iterations), or one
/// without (the file's one iteration). `spin_if_missing` (s_x, s_y, s_s): the spin of
/// every particle when the group has no spin record at all (a file of a code without
/// spin); `*spin_defaulted` then says so. Without it, a missing spin is an error.
Particles read_openpmd_beam(const std::string& path, int64_t iteration, const Reference& ref,
                            std::vector<double>& deltas, std::size_t count = 0, std::size_t max_count = 100000000,
                            const double* spin_if_missing = nullptr, bool* spin_defaulted = nullptr);
}  // namespace sextant
