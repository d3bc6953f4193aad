/* ----------------------------------------------------------------------
   Patch geometry of the tribocharging patch model (docs/model.md, "Patch model"):
   reproducible generator placement, nearest-patch lookup in the body
   frame, and quaternion rotation / integration. Plain inputs and outputs,
   no LAMMPS dependency, so unit tests drive it through tribodem_physics.so.
------------------------------------------------------------------------- */

#ifndef TRIBODEM_PATCH_GEOMETRY_H
#define TRIBODEM_PATCH_GEOMETRY_H

#include <cmath>
#include <cstdint>

namespace TriboDEM {

// SplitMix64: tiny, portable, reproducible on every platform and rank count.
// One stream per grain, seeded from (seed, patch key), so a grain's patches do not
// depend on which rank creates it or on the order of creation.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : s(state) {}
  uint64_t next()
  {
    uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // uniform in [0,1) with 53 random bits
  double uniform() { return (next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t s;
};

// seed of the stream of grain `tag` (mixes both so nearby IDs give unrelated streams)
uint64_t grain_stream_seed(int64_t seed, int64_t tag);

// Ideal angular spacing of n generators on the unit sphere (3D: sqrt(4 pi / n)) or
// circle (2D: 2 pi / n); d_0 = factor * R * ideal_spacing (docs/model.md, "Patch model").
double ideal_angular_spacing(int n, int dimension);

struct PatchSet {
  // outputs of generate_patches(): unit generator vectors (body frame) and donor flags
  double *gen;      // 3*n values (x,y,z per patch; z = 0 in 2D)
  int *donor;       // n flags: 1 donor, 0 acceptor
};

enum GenerateStatus { GENERATE_OK = 0, GENERATE_INFEASIBLE = 1 };
constexpr int GENERATE_RESTARTS = 50;    // fresh placements tried before giving up

// Place n generators uniformly on the unit sphere (dimension 3) or circle (2), rejecting
// candidates closer than min_angle (great-circle distance / R) to a placed one, at most
// max_tries candidates per generator (the whole placement restarts if it jams, at most
// GENERATE_RESTARTS times); then make each patch a donor with probability p.
// Returns GENERATE_INFEASIBLE if no placement succeeded (d_0 too large).
int generate_patches(int64_t seed, int64_t tag, int n, int dimension, double min_angle,
                     double p, int max_tries, PatchSet out);

// index of the generator nearest (largest dot product = smallest great-circle distance)
// to the body-frame unit direction dir
inline int nearest_patch(const double *gen, int n, const double *dir)
{
  // the first largest dot product, by selection (compiled to maxsd/cmov) rather than a branch:
  // which generator wins is unpredictable
  int best = 0;
  double bestdot = -2.0;
  for (int k = 0; k < n; k++) {
    const double d = gen[3 * k] * dir[0] + gen[3 * k + 1] * dir[1] + gen[3 * k + 2] * dir[2];
    const bool better = d > bestdot;
    best = better ? k : best;
    bestdot = better ? d : bestdot;
  }
  return best;
}

// Unit quaternion q = (w, x, y, z) maps body-frame vectors to the world frame.
inline void quat_rotate(const double *q, const double *v, double *out)
{
  // v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
  const double tx = 2.0 * (q[2] * v[2] - q[3] * v[1]);
  const double ty = 2.0 * (q[3] * v[0] - q[1] * v[2]);
  const double tz = 2.0 * (q[1] * v[1] - q[2] * v[0]);
  out[0] = v[0] + q[0] * tx + (q[2] * tz - q[3] * ty);
  out[1] = v[1] + q[0] * ty + (q[3] * tx - q[1] * tz);
  out[2] = v[2] + q[0] * tz + (q[1] * ty - q[2] * tx);
}

// world -> body: rotation by the conjugate quaternion
inline void quat_rotate_inverse(const double *q, const double *v, double *out)
{
  const double qc[4] = {q[0], -q[1], -q[2], -q[3]};
  quat_rotate(qc, v, out);
}

// Advance q by the exact rotation of angle |w| dt about w/|w| (w: world-frame angular
// velocity, docs/model.md, "Patch model"): q <- dq(w dt) * q, then renormalise so that round-off
// never accumulates into a non-unit quaternion.
void quat_integrate(double *q, const double *w, double dt);

}    // namespace TriboDEM

#endif
