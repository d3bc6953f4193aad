/* Patch geometry of the tribocharging model; see tribo_patch_geometry.h. */

#include "tribo_patch_geometry.h"

namespace TriboDEM {

uint64_t grain_stream_seed(int64_t seed, int64_t tag)
{
  SplitMix64 mix(static_cast<uint64_t>(seed) * 0xD1B54A32D192ED03ULL);
  return mix.next() ^ (static_cast<uint64_t>(tag) * 0x9E3779B97F4A7C15ULL);
}

double ideal_angular_spacing(int n, int dimension)
{
  if (dimension == 2) return 2.0 * M_PI / n;
  return std::sqrt(4.0 * M_PI / n);
}

static void random_direction(SplitMix64 &rng, int dimension, double *v)
{
  // docs/model.md, "Patch model": theta = 2 pi u, phi = acos(2 v - 1) is uniform on the sphere
  const double theta = 2.0 * M_PI * rng.uniform();
  if (dimension == 2) {
    v[0] = std::cos(theta);
    v[1] = std::sin(theta);
    v[2] = 0.0;
    return;
  }
  const double cosphi = 2.0 * rng.uniform() - 1.0;
  const double sinphi = std::sqrt(std::fmax(0.0, 1.0 - cosphi * cosphi));
  v[0] = std::cos(theta) * sinphi;
  v[1] = std::sin(theta) * sinphi;
  v[2] = cosphi;
}

// one sequential placement attempt: false if some generator found no room (jammed)
static bool place_generators(SplitMix64 &rng, int n, int dimension, double cosmin,
                             bool reject_all, int max_tries, double *gen)
{
  for (int k = 0; k < n; k++) {
    double *g = gen + 3 * k;
    bool accepted = false;
    for (int tries = 0; !accepted; tries++) {
      if (tries >= max_tries) return false;
      random_direction(rng, dimension, g);
      accepted = true;
      for (int m = 0; m < k && accepted; m++) {
        const double *h = gen + 3 * m;
        const double dot = g[0] * h[0] + g[1] * h[1] + g[2] * h[2];
        if (reject_all || dot > cosmin) accepted = false;
      }
    }
  }
  return true;
}

int generate_patches(int64_t seed, int64_t tag, int n, int dimension, double min_angle,
                     double p, int max_tries, PatchSet out)
{
  SplitMix64 rng(grain_stream_seed(seed, tag));
  // great-circle distance < d_0  <=>  dot product > cos(d_0 / R)
  const bool reject_all = (min_angle > M_PI);
  const double cosmin = std::cos(std::fmin(min_angle, M_PI));
  // sequential placement can jam before n generators fit: start the grain over (same
  // stream, so still reproducible) a bounded number of times before declaring d_0 infeasible
  bool placed = false;
  for (int restart = 0; restart < GENERATE_RESTARTS && !placed; restart++)
    placed = place_generators(rng, n, dimension, cosmin, reject_all, max_tries, out.gen);
  if (!placed) return GENERATE_INFEASIBLE;
  for (int k = 0; k < n; k++) out.donor[k] = (rng.uniform() < p) ? 1 : 0;
  return GENERATE_OK;
}

void quat_integrate(double *q, const double *w, double dt)
{
  const double w2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
  if (w2 > 0.0) {
    // dq = (cos(h), sin(h) w/|w|), h = |w| dt / 2. For the small angles of a DEM step the
    // Taylor series is exact to round-off (next term h^10/10! < 3e-17 h^0 for h < 0.05)
    // and avoids sin, cos and a division
    const double h2 = 0.25 * w2 * dt * dt;
    double c, s;    // cos(h), sin(h)/|w|
    if (h2 < 0.0025) {
      // Horner form with reciprocal constants (multiplications, no divisions)
      constexpr double c2 = 1.0 / 2, c4 = 1.0 / 12, c6 = 1.0 / 30, c8 = 1.0 / 56, c10 = 1.0 / 90;
      constexpr double s3 = 1.0 / 6, s5 = 1.0 / 20, s7 = 1.0 / 42, s9 = 1.0 / 72;
      c = 1.0 - h2 * c2 * (1.0 - h2 * c4 * (1.0 - h2 * c6 * (1.0 - h2 * c8 * (1.0 - h2 * c10))));
      s = 0.5 * dt * (1.0 - h2 * s3 * (1.0 - h2 * s5 * (1.0 - h2 * s7 * (1.0 - h2 * s9))));
    } else {
      const double wmag = std::sqrt(w2);
      c = std::cos(0.5 * wmag * dt);
      s = std::sin(0.5 * wmag * dt) / wmag;
    }
    const double d[4] = {c, s * w[0], s * w[1], s * w[2]};
    // Hamilton product d * q
    const double r0 = d[0] * q[0] - d[1] * q[1] - d[2] * q[2] - d[3] * q[3];
    const double r1 = d[0] * q[1] + d[1] * q[0] + d[2] * q[3] - d[3] * q[2];
    const double r2 = d[0] * q[2] - d[1] * q[3] + d[2] * q[0] + d[3] * q[1];
    const double r3 = d[0] * q[3] + d[1] * q[2] - d[2] * q[1] + d[3] * q[0];
    q[0] = r0;
    q[1] = r1;
    q[2] = r2;
    q[3] = r3;
  }
  const double inv = 1.0 / std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int k = 0; k < 4; k++) q[k] *= inv;
}

}    // namespace TriboDEM
