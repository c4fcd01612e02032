#include "bond_cdem.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix_cdem_breaks.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <mpi.h>
#include <numbers>

using namespace LAMMPS_NS;

namespace {
constexpr double PI = std::numbers::pi;

inline double dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void cross(const double *a, const double *b, double *c)
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

// turn a vector that lay in the old bond plane into the plane normal to n and rotate it about n by
// angle (the pair's mean spin about the bond axis over the step, ~1e-6 rad: first order), keeping
// its length
void follow_plane(double *vec, const double *n, double angle)
{
  const double mag2 = dot(vec, vec);
  if (mag2 == 0.0) return;
  const double p = dot(vec, n);
  double t[3];
  cross(n, vec, t);
  for (int k = 0; k < 3; k++) vec[k] += angle * t[k] - p * n[k];
  const double m2 = dot(vec, vec);
  if (m2 == 0.0) return;
  const double scale = std::sqrt(mag2 / m2);
  for (int k = 0; k < 3; k++) vec[k] *= scale;
}

// cap a vector's length at cap; returns the part of its length beyond the cap (0 when within)
double clip(double *vec, int n, double cap)
{
  double mag2 = 0.0;
  for (int k = 0; k < n; k++) mag2 += vec[k] * vec[k];
  const double mag = std::sqrt(mag2);
  if (mag <= cap) return 0.0;
  for (int k = 0; k < n; k++) vec[k] *= cap / mag;
  return mag - cap;
}

// splitmix64: a well-mixed 64-bit hash (Steele, Lea and Flood 2014)
inline uint64_t mix64(uint64_t z)
{
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// strength factor of the bond between particles ta < tb: 1 + cv z with z standard normal from a hash
// of the two ids and the seed (the same on every rank and after a restart, whatever the
// decomposition), truncated below at 0.1
double strength_factor(tagint ta, tagint tb, double cv, double seed)
{
  if (cv <= 0.0) return 1.0;
  const uint64_t h1 = mix64(mix64((uint64_t) ta) ^ mix64((uint64_t) tb + (uint64_t) seed * 0x632BE59BD9B4E019ULL));
  const uint64_t h2 = mix64(h1);
  const double u1 = ((double) (h1 >> 11) + 0.5) * (1.0 / 9007199254740992.0);    // (0, 1)
  const double u2 = (double) (h2 >> 11) * (1.0 / 9007199254740992.0);
  const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * PI * u2);
  return std::max(0.1, 1.0 + cv * z);
}

// Hentz's normal law: tension-positive force (N) at opening u (m) after a largest opening umax
double hentz_normal(double u, double umax, double kn, double d_el, double d_max, double fmax)
{
  if (u <= 0.0 || umax <= d_el) return kn * u;
  double envelope = fmax * (d_max - umax) / (d_max - d_el);
  return envelope * u / umax;    // secant unloading towards the bonded distance
}

// the cohesive law's envelope, traction over strength at x = (delta - delta_0) / w_c in [0, 1)
double softening_shape(int law, double x)
{
  switch (law) {
    case BondCdem::LINEAR: return 1.0 - x;
    case BondCdem::BILINEAR: return (x <= 0.2) ? 1.0 - 4.0 * x : 0.25 * (1.0 - x);
    default: return std::pow(100.0, -x);
  }
}

// k of w_c = k G_b / sigma_t: the envelope's area over x in [0, 1] is 1 / k
double softening_factor_k(int law)
{
  switch (law) {
    case BondCdem::LINEAR: return 2.0;
    case BondCdem::BILINEAR: return 5.0;
    default: return std::log(100.0) / 0.99;
  }
}

// energy (J) Hentz's normal law has dissipated once the opening reached umax
double hentz_dissipated(double umax, double d_el, double d_max, double fmax)
{
  if (umax <= d_el) return 0.0;
  if (umax >= d_max) return 0.5 * fmax * d_max;
  double envelope = fmax * (d_max - umax) / (d_max - d_el);
  double work = 0.5 * fmax * d_el + 0.5 * (umax - d_el) * (fmax + envelope);
  return work - 0.5 * envelope * umax;
}
}    // namespace

BondCdem::BondCdem(LAMMPS *lmp) :
    Bond(lmp), hist_index(-1), breaks(nullptr), model(nullptr), emod(nullptr), krat(nullptr),
    lambda(nullptr), sigma_t(nullptr), cohesion(nullptr), tan_phi(nullptr), beta(nullptr), zeta(nullptr),
    softening(nullptr), scatter(nullptr), seed(nullptr), law(nullptr), slot_cache(nullptr), nmax_cache(0), cache_lastcall(-1)
{
  partial_flag = 1;
  writedata = 0;
  single_extra = 1;    // compute bond/local b1: the bond's damage
  svector = new double[1];
}

BondCdem::~BondCdem()
{
  delete[] svector;
  memory->destroy(slot_cache);
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(model);
    memory->destroy(emod);
    memory->destroy(krat);
    memory->destroy(lambda);
    memory->destroy(sigma_t);
    memory->destroy(cohesion);
    memory->destroy(scatter);
    memory->destroy(seed);
    memory->destroy(law);
    memory->destroy(tan_phi);
    memory->destroy(beta);
    memory->destroy(zeta);
    memory->destroy(softening);
  }
}

void BondCdem::allocate()
{
  allocated = 1;
  const int np1 = atom->nbondtypes + 1;
  memory->create(setflag, np1, "bond:setflag");
  for (int i = 1; i < np1; i++) setflag[i] = 0;
  memory->create(model, np1, "bond:model");
  memory->create(emod, np1, "bond:emod");
  memory->create(krat, np1, "bond:krat");
  memory->create(lambda, np1, "bond:lambda");
  memory->create(sigma_t, np1, "bond:sigma_t");
  memory->create(cohesion, np1, "bond:cohesion");
  memory->create(scatter, np1, "bond:scatter");
  memory->create(seed, np1, "bond:seed");
  memory->create(law, np1, "bond:law");
  memory->create(tan_phi, np1, "bond:tan_phi");
  memory->create(beta, np1, "bond:beta");
  memory->create(zeta, np1, "bond:zeta");
  memory->create(softening, np1, "bond:softening");
}

void BondCdem::settings(int narg, char **arg)
{
  if (narg != 1) error->all(FLERR, "Illegal bond_style cdem command: bond_style cdem HISTORY_ARRAY_NAME");
  hist_name = arg[0];
}

void BondCdem::coeff(int narg, char **arg)
{
  if (narg != 14)
    error->all(FLERR, "bond_coeff cdem: need T model E krat lambda sigma_t c phi beta zeta softening cv seed law, got {} values", narg);
  if (!allocated) allocate();
  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);

  int m_model = utils::inumeric(FLERR, arg[1], false, lmp);
  double v[11];
  for (int k = 0; k < 11; k++) v[k] = utils::numeric(FLERR, arg[2 + k], false, lmp);
  if (m_model != PARALLEL && m_model != HENTZ && m_model != STEEL && m_model != COHESIVE)
    error->all(FLERR, "bond_coeff cdem: model must be 1 (parallel bond), 2 (Hentz), 3 (steel) or 4 (cohesive), got {}", m_model);
  const int m_law = utils::inumeric(FLERR, arg[13], false, lmp);
  if (m_model == COHESIVE && (m_law < LINEAR || m_law > EXPONENTIAL))
    error->all(FLERR, "bond_coeff cdem: the cohesive model's law must be 1 (linear), 2 (bilinear) or 3 (exponential), got {}", m_law);
  if (m_model != COHESIVE && m_law != NO_LAW)
    error->all(FLERR, "bond_coeff cdem: only the cohesive model (4) takes a softening law, got law {} for model {}", m_law, m_model);
  if (v[0] <= 0.0) error->all(FLERR, "bond_coeff cdem: E must be > 0, got {}", v[0]);
  if (v[1] <= 0.0) error->all(FLERR, "bond_coeff cdem: krat must be > 0, got {}", v[1]);
  if (v[2] <= 0.0) error->all(FLERR, "bond_coeff cdem: lambda must be > 0, got {}", v[2]);
  if (v[3] <= 0.0 || v[4] <= 0.0) error->all(FLERR, "bond_coeff cdem: sigma_t and c must be > 0");
  if (v[5] < 0.0 || v[5] >= 90.0) error->all(FLERR, "bond_coeff cdem: phi must be in [0, 90) degrees, got {}", v[5]);
  if (v[6] < 0.0 || v[6] > 1.0) error->all(FLERR, "bond_coeff cdem: beta must be in [0, 1], got {}", v[6]);
  if (v[7] < 0.0 || v[7] >= 1.0) error->all(FLERR, "bond_coeff cdem: zeta must be in [0, 1), got {}", v[7]);
  if (v[8] < 0.0) error->all(FLERR, "bond_coeff cdem: softening must be >= 0, got {}", v[8]);
  if (m_model == COHESIVE && !(v[8] > 0.0))
    error->all(FLERR, "bond_coeff cdem: the cohesive model's fracture energy (softening, J/m^2) must be > 0, got {}", v[8]);
  if (m_model == STEEL && !(v[8] > v[3] / v[0]))
    error->all(FLERR, "bond_coeff cdem: steel's fracture strain ({}) must exceed its yield strain f_y / E ({})", v[8], v[3] / v[0]);
  if (v[9] < 0.0 || v[9] > 1.0) error->all(FLERR, "bond_coeff cdem: strength scatter cv must be in [0, 1], got {}", v[9]);
  if (v[10] < 0.0) error->all(FLERR, "bond_coeff cdem: seed must be >= 0, got {}", v[10]);

  for (int i = ilo; i <= ihi; i++) {
    model[i] = m_model;
    emod[i] = v[0];
    krat[i] = v[1];
    lambda[i] = v[2];
    sigma_t[i] = v[3];
    cohesion[i] = v[4];
    tan_phi[i] = std::tan(v[5] * PI / 180.0);
    beta[i] = v[6];
    zeta[i] = v[7];
    softening[i] = v[8];
    scatter[i] = v[9];
    seed[i] = v[10];
    law[i] = m_law;
    setflag[i] = 1;
  }
}

void BondCdem::init_style()
{
  if (!atom->radius_flag || !atom->omega_flag || !atom->torque_flag || !atom->rmass_flag)
    error->all(FLERR, "bond style cdem needs per-atom radius, rmass, omega and torque (atom_style bpm/sphere or sphere + bond)");
  if (!comm->ghost_velocity) error->all(FLERR, "bond style cdem needs comm_modify vel yes");
  int flag, cols;
  hist_index = atom->find_custom(hist_name.c_str(), flag, cols);
  if (hist_index < 0 || flag != 1 || cols == 0)
    error->all(FLERR, "bond style cdem: no per-atom double array d2_{} (define it with fix property/atom)", hist_name);
  if (cols < atom->bond_per_atom * NHIST)
    error->all(FLERR, "bond style cdem: d2_{} has {} columns, needs bond_per_atom x {} = {}", hist_name, cols,
               (int) NHIST, atom->bond_per_atom * NHIST);
  auto fixes = modify->get_fix_by_style("^cdem/bond/breaks$");
  if (fixes.size() != 1) error->all(FLERR, "bond style cdem needs exactly one fix cdem/bond/breaks");
  breaks = dynamic_cast<FixCdemBreaks *>(fixes[0]);
}

double **BondCdem::history() const
{
  return atom->darray[hist_index];
}

int BondCdem::find_slot(int i, tagint partner) const
{
  for (int m = 0; m < atom->num_bond[i]; m++)
    if (atom->bond_atom[i][m] == partner) return m;
  return -1;
}

void BondCdem::rebuild_slot_cache()
{
  const int nbondlist = neighbor->nbondlist;
  if (2 * nbondlist > nmax_cache) {
    memory->destroy(slot_cache);
    nmax_cache = 2 * nbondlist;
    memory->create(slot_cache, nmax_cache, "bond:slot_cache");
  }
  int **bondlist = neighbor->bondlist;
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  for (int n = 0; n < nbondlist; n++) {
    const int i = bondlist[n][0], j = bondlist[n][1];
    slot_cache[2 * n] = (i < nlocal) ? find_slot(i, tag[j]) : -1;
    slot_cache[2 * n + 1] = (j < nlocal) ? find_slot(j, tag[i]) : -1;
  }
  cache_lastcall = neighbor->lastcall;
}

double *BondCdem::slot(int i, tagint partner, int &m) const
{
  m = find_slot(i, partner);
  return (m >= 0) ? &history()[i][m * NHIST] : nullptr;
}

void BondCdem::remove_bond(int i, tagint partner)
{
  int m;
  double *h = slot(i, partner, m);
  if (!h) return;
  int last = atom->num_bond[i] - 1;
  double *hl = &history()[i][last * NHIST];
  if (m != last) {
    atom->bond_type[i][m] = atom->bond_type[i][last];
    atom->bond_atom[i][m] = atom->bond_atom[i][last];
    for (int k = 0; k < NHIST; k++) h[k] = hl[k];
  }
  for (int k = 0; k < NHIST; k++) hl[k] = 0.0;
  atom->num_bond[i]--;
}

// the state of bondlist entry n on particle a and on b (nullptr where the particle is a ghost)
void BondCdem::bond_state(int n, int a, int b, bool cached, double *&ha, double *&hb) const
{
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  double **state = history();
  int ma, mb;
  if (cached) {    // the cache follows the bond list's order of the two particles
    const bool listed = neighbor->bondlist[n][0] == a;
    ma = slot_cache[2 * n + (listed ? 0 : 1)];
    mb = slot_cache[2 * n + (listed ? 1 : 0)];
  } else {
    ma = (a < nlocal) ? find_slot(a, tag[b]) : -1;
    mb = (b < nlocal) ? find_slot(b, tag[a]) : -1;
  }
  ha = (ma >= 0) ? &state[a][ma * NHIST] : nullptr;
  hb = (mb >= 0) ? &state[b][mb * NHIST] : nullptr;
  if (!ha && !hb) error->one(FLERR, "bond style cdem: no state stored for bond {}-{}", tag[a], tag[b]);
}

// the bond's section from the radii (m) and its springs: steel's over its rest length r0 (m), the
// others' over Ra + Rb
void BondCdem::section(int type, double ra, double rb, double r0, BondGeometry &g) const
{
  g.type = type;
  g.rbond = lambda[type] * std::min(ra, rb);
  g.area = PI * g.rbond * g.rbond;
  g.inertia = 0.25 * PI * g.rbond * g.rbond * g.rbond * g.rbond;
  g.polar = 2.0 * g.inertia;
  g.kn = emod[type] / (model[type] == STEEL ? r0 : ra + rb);    // Pa/m
  g.ks = g.kn / krat[type];
}

// the bond's geometry and motion this step; on first sight its reference state goes into s: rest
// length (m), point (m) and normal dashpot (N s/m)
void BondCdem::bond_geometry(int a, int b, int type, double *s, BondGeometry &g) const
{
  double **x = atom->x, **v = atom->v, **omega = atom->omega;
  const double ra = atom->radius[a], rb = atom->radius[b];
  g.a = a;
  g.b = b;
  g.advance = !update->setupflag;
  for (int k = 0; k < 3; k++) g.del[k] = x[b][k] - x[a][k];
  g.dist = std::sqrt(dot(g.del, g.del));
  for (int k = 0; k < 3; k++) g.nrm[k] = g.del[k] / g.dist;
  const double la = ra + 0.5 * (g.dist - ra - rb);    // from a's centre to the bond's point
  for (int k = 0; k < 3; k++) g.da[k] = la * g.nrm[k];
  for (int k = 0; k < 3; k++) g.db[k] = g.da[k] - g.del[k];

  const bool first = s[R0] == 0.0;
  if (first) {
    s[R0] = g.dist;
    for (int k = 0; k < 3; k++) s[XREF + k] = x[a][k] + g.da[k];
  }
  section(type, ra, rb, s[R0], g);
  if (first) {
    const double meff = atom->rmass[a] * atom->rmass[b] / (atom->rmass[a] + atom->rmass[b]);
    s[GN] = 2.0 * zeta[type] * std::sqrt(meff * g.kn * g.area);
  }
  g.u = g.dist - s[R0];

  double wa[3], wb[3];
  cross(omega[a], g.da, wa);
  cross(omega[b], g.db, wb);
  for (int k = 0; k < 3; k++) g.vrel[k] = (v[b][k] + wb[k]) - (v[a][k] + wa[k]);
  g.vn = dot(g.vrel, g.nrm);
}

// one step of the incremental springs: the shear force (N) and bending moment (N m) turn with the bond
// plane, then take this step's shear, bending and twisting; the largest opening (m) is kept (not steel's)
void BondCdem::increment(const BondGeometry &g, double *s) const
{
  double **omega = atom->omega;
  const double *nrm = g.nrm;
  const int a = g.a, b = g.b;
  const double dt = update->dt;
  double *fs = &s[FS], *mbv = &s[MB];
  const double spin = 0.5 * dt * (dot(omega[a], nrm) + dot(omega[b], nrm));
  follow_plane(fs, nrm, spin);
  follow_plane(mbv, nrm, spin);
  for (int k = 0; k < 3; k++) fs[k] -= g.ks * g.area * dt * (g.vrel[k] - g.vn * nrm[k]);
  if (model[g.type] != HENTZ) {    // Hentz's bond carries no moment
    double wrel[3] = {omega[b][0] - omega[a][0], omega[b][1] - omega[a][1], omega[b][2] - omega[a][2]};
    const double wt = dot(wrel, nrm);
    for (int k = 0; k < 3; k++) mbv[k] -= g.kn * g.inertia * dt * (wrel[k] - wt * nrm[k]);
    s[MT] -= g.ks * g.polar * dt * wt;
  }
  if (model[g.type] != STEEL && model[g.type] != COHESIVE && g.u > s[UMAX]) s[UMAX] = g.u;
}

// force on b (a gets the opposite: N) and the torques about each centre (N m), tallied with the
// dashpot's work (J) and the bond's energy (J)
void BondCdem::apply_forces(const BondGeometry &g, const double *s, const BondResponse &r)
{
  double **f = atom->f, **torque = atom->torque;
  const int a = g.a, b = g.b;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  const double *fs = &s[FS], *mbv = &s[MB];

  const double fn = -r.tn - s[GN] * g.vn;
  double fb[3], ta[3], tb[3];
  for (int k = 0; k < 3; k++) fb[k] = fn * g.nrm[k] + r.keep * fs[k];
  cross(g.db, fb, tb);
  cross(g.da, fb, ta);    // torque on a is da x (-fb): subtracted below
  for (int k = 0; k < 3; k++) {
    const double moment = r.keep * (mbv[k] + s[MT] * g.nrm[k]);
    tb[k] += moment;
    ta[k] = -ta[k] - moment;
  }
  if (g.advance && a < nlocal) breaks->tally(FixCdemBreaks::E_DASHPOT, s[GN] * g.vn * g.vn * update->dt);

  if (newton_bond || a < nlocal) {
    for (int k = 0; k < 3; k++) {
      f[a][k] -= fb[k];
      torque[a][k] += ta[k];
    }
  }
  if (newton_bond || b < nlocal) {
    for (int k = 0; k < 3; k++) {
      f[b][k] += fb[k];
      torque[b][k] += tb[k];
    }
  }
  if (evflag)
    ev_tally_xyz(a, b, nlocal, newton_bond, r.energy, -fb[0], -fb[1], -fb[2], -g.del[0], -g.del[1], -g.del[2]);
}

// record the broken bond (on a's rank), tally it with the energy it releases (J) and remove it from both
// particles and from this step's bond list
void BondCdem::break_bond(int n, const BondGeometry &g, const double *s, const BondResponse &r)
{
  double **x = atom->x;
  tagint *tag = atom->tag;
  const int a = g.a, b = g.b;
  const int nlocal = atom->nlocal;
  if (a < nlocal) {
    double row[FixCdemBreaks::NCOLS] = {(double) tag[a], (double) tag[b], (double) update->ntimestep,
                                        x[a][0] + g.da[0], x[a][1] + g.da[1], x[a][2] + g.da[2],
                                        s[XREF], s[XREF + 1], s[XREF + 2], (double) r.mode, r.tn, r.fs_mag,
                                        r.mb_mag, r.mt_mag, r.energy};
    breaks->add_break(row);
    breaks->tally(FixCdemBreaks::N_BROKEN, 1.0);
    breaks->tally(FixCdemBreaks::N_BROKEN + r.mode, 1.0);
    breaks->tally(FixCdemBreaks::E_RELEASED, r.energy);
  }
  if (a < nlocal) remove_bond(a, tag[b]);
  if (b < nlocal) remove_bond(b, tag[a]);
  neighbor->bondlist[n][2] = 0;
  cache_lastcall = -1;    // slots moved: rebuild the cache next step
}

// this bond's strength factor (the same whichever particle asks)
double BondCdem::strength(int type, tagint ti, tagint tj) const
{
  return strength_factor(std::min(ti, tj), std::max(ti, tj), scatter[type], seed[type]);
}

// elastic energy (J) of the normal, shear, bending and twisting springs, from the squared normal force
// (tn: N), shear force (N^2) and moments (N^2 m^2)
double BondCdem::elastic_energy(const BondGeometry &g, double tn, double fs2, double mb2, double mt2) const
{
  return 0.5 * (tn * tn / (g.kn * g.area) + fs2 / (g.ks * g.area) + mb2 / (g.kn * g.inertia) +
                mt2 / (g.ks * g.polar));
}

// parallel bond: linear springs; it breaks in tension (or bending) when the largest normal stress (Pa)
// reaches sigma_t, in shear (or twisting) when the largest shear stress reaches c - sigma tan(phi)
BondCdem::BondResponse BondCdem::parallel_law(const BondGeometry &g, const double *s) const
{
  const int type = g.type;
  const double sf = strength(type, atom->tag[g.a], atom->tag[g.b]);
  BondResponse r;
  r.tn = g.kn * g.area * g.u;
  r.fs_mag = std::sqrt(dot(&s[FS], &s[FS]));
  r.mb_mag = std::sqrt(dot(&s[MB], &s[MB]));
  r.mt_mag = std::fabs(s[MT]);
  r.mode = 0;
  if (g.advance) {
    const double s_axial = r.tn / g.area, s_bend = beta[type] * r.mb_mag * g.rbond / g.inertia;
    const double t_shear = r.fs_mag / g.area, t_twist = beta[type] * r.mt_mag * g.rbond / g.polar;
    if (s_axial + s_bend >= sf * sigma_t[type])
      r.mode = (s_axial >= s_bend) ? TENSION : BENDING;
    else if (t_shear + t_twist >= sf * cohesion[type] - s_axial * tan_phi[type])
      r.mode = (t_shear >= t_twist) ? SHEAR : TWISTING;
  }
  if (r.mode || eflag_either)
    r.energy = elastic_energy(g, r.tn, r.fs_mag * r.fs_mag, r.mb_mag * r.mb_mag, r.mt_mag * r.mt_mag);
  return r;
}

// Hentz's law for a bond of strength factor sf
BondCdem::HentzLimits BondCdem::hentz_limits(const BondGeometry &g, double sf) const
{
  HentzLimits hz;
  hz.knf = g.kn * g.area;
  hz.fmax = sf * sigma_t[g.type] * g.area;
  hz.d_el = hz.fmax / hz.knf;
  hz.d_max = (softening[g.type] + 1.0) * hz.d_el;
  return hz;
}

// Hentz's normal force (N, tension positive) after a largest opening umax (m)
double BondCdem::hentz_force(const BondGeometry &g, double umax, const HentzLimits &hz) const
{
  return hentz_normal(g.u, std::min(umax, hz.d_max), hz.knf, hz.d_el, hz.d_max, hz.fmax);
}

// energy (J) Hentz's bond holds: the normal force's secant and the shear spring (fs2: N^2)
double BondCdem::hentz_energy(const BondGeometry &g, double tn, double fs2) const
{
  return 0.5 * (tn * g.u + fs2 / (g.ks * g.area));
}

// Hentz's bond: it breaks in tension when the largest opening reaches D_max, in shear when the shear
// force reaches c A - F_n tan(phi); the energy the softening dissipated this step (J) is tallied
BondCdem::BondResponse BondCdem::hentz_law(const BondGeometry &g, const double *s, double umax_old)
{
  const int type = g.type;
  const double sf = strength(type, atom->tag[g.a], atom->tag[g.b]);
  const HentzLimits hz = hentz_limits(g, sf);
  BondResponse r;
  r.fs_mag = std::sqrt(dot(&s[FS], &s[FS]));
  r.mb_mag = 0.0;
  r.mt_mag = 0.0;
  r.mode = 0;
  // at D_max the bond breaks with what it holds there: nothing after softening, all of its
  // elastic energy without (softening 0, D_max = the elastic limit)
  if (g.advance && s[UMAX] >= hz.d_max) r.mode = TENSION;
  r.tn = hentz_force(g, s[UMAX], hz);
  if (g.advance && !r.mode && r.fs_mag >= sf * cohesion[type] * g.area - r.tn * tan_phi[type]) r.mode = SHEAR;
  if (r.mode || eflag_either) r.energy = hentz_energy(g, r.tn, r.fs_mag * r.fs_mag);
  if (g.advance && g.a < atom->nlocal && s[UMAX] > umax_old)
    breaks->tally(FixCdemBreaks::E_SOFTENING,
                  hentz_dissipated(std::min(s[UMAX], hz.d_max), hz.d_el, hz.d_max, hz.fmax) -
                      hentz_dissipated(umax_old, hz.d_el, hz.d_max, hz.fmax));
  return r;
}

// steel's axial force (N, tension positive): the elastic one from the opening less the plastic
// elongation s[UMAX], capped at f_y A; du: the elongation beyond the cap (m, 0 within it)
double BondCdem::steel_axial(const BondGeometry &g, const double *s, double &du) const
{
  const double yield = sigma_t[g.type] * g.area;
  double tn = g.kn * g.area * (g.u - s[UMAX]);
  du = 0.0;
  if (std::fabs(tn) > yield) {
    const double cap = std::copysign(yield, tn);
    du = (tn - cap) / (g.kn * g.area);
    tn = cap;
  }
  return tn;
}

// steel, elastic-perfectly plastic: each force and moment returns to its yield surface and the work
// beyond it (J) is tallied; it breaks in tension at the fracture strain
BondCdem::BondResponse BondCdem::steel_law(const BondGeometry &g, double *s)
{
  const int type = g.type;
  const double fy = sigma_t[type], ty = cohesion[type];    // Pa
  const double r3 = g.rbond * g.rbond * g.rbond;
  double *fs = &s[FS], *mbv = &s[MB];
  BondResponse r;
  double du;
  r.tn = steel_axial(g, s, du);
  if (g.advance) {
    double plastic = 0.0;
    if (du != 0.0) {
      s[UMAX] += du;
      plastic += std::fabs(r.tn * du);
    }
    const double m_bend = fy * 4.0 / 3.0 * r3, f_shear = ty * g.area, m_twist = ty * 2.0 / 3.0 * PI * r3;
    plastic += m_bend * clip(mbv, 3, m_bend) / (g.kn * g.inertia);
    plastic += f_shear * clip(fs, 3, f_shear) / (g.ks * g.area);
    plastic += m_twist * clip(&s[MT], 1, m_twist) / (g.ks * g.polar);
    if (g.a < atom->nlocal) breaks->tally(FixCdemBreaks::E_PLASTIC, plastic);
  }
  r.fs_mag = std::sqrt(dot(fs, fs));
  r.mb_mag = std::sqrt(dot(mbv, mbv));
  r.mt_mag = std::fabs(s[MT]);
  r.mode = (g.advance && g.u >= softening[type] * s[R0]) ? TENSION : 0;    // ductile fracture
  if (r.mode || eflag_either)
    r.energy = elastic_energy(g, r.tn, r.fs_mag * r.fs_mag, r.mb_mag * r.mb_mag, r.mt_mag * r.mt_mag);
  return r;
}

// m: the cohesive bond's critical opening w_c = k G_b / (f sigma_t) for strength factor sf
double BondCdem::critical_opening(int type, double sf) const
{
  return softening_factor_k(law[type]) * softening[type] / (sf * sigma_t[type]);
}

// the cohesive bond's forces and energy from its stored (undamaged) springs and damage, without
// advancing it: the normal force (tension damaged, compression not), the shear force's and moments'
// share keep = 1 - D, and (detail: what a break record or the energy tally needs) the magnitudes it
// transmits and the elastic energy it holds (J)
BondCdem::BondResponse BondCdem::cohesive_state(const BondGeometry &g, const double *s, bool detail) const
{
  BondResponse r;
  const double d = s[DMG];
  const double tn0 = g.kn * g.area * g.u;
  r.keep = 1.0 - d;
  r.tn = (tn0 > 0.0) ? r.keep * tn0 : tn0;
  r.mode = 0;
  if (!detail) return r;
  r.fs_mag = r.keep * std::sqrt(dot(&s[FS], &s[FS]));
  r.mb_mag = r.keep * std::sqrt(dot(&s[MB], &s[MB]));
  r.mt_mag = r.keep * std::fabs(s[MT]);
  const double fs2 = dot(&s[FS], &s[FS]), mb2 = dot(&s[MB], &s[MB]), mt2 = s[MT] * s[MT];
  const double tension = std::max(tn0, 0.0), compression = std::min(tn0, 0.0);
  r.energy = r.keep * elastic_energy(g, tension, fs2, mb2, mt2) + elastic_energy(g, compression, 0.0, 0.0, 0.0);
  return r;
}

// cohesive bond: the parallel bond's check starts the softening; the damage follows the largest
// effective separation along the law's envelope and the bond breaks at the critical opening. The
// energy dissipated this step, psi_0 dD, is tallied as softening
BondCdem::BondResponse BondCdem::cohesive_law(const BondGeometry &g, double *s)
{
  const int type = g.type;
  if (g.advance) {
    const double sf = strength(type, atom->tag[g.a], atom->tag[g.b]);
    const double tn0 = g.kn * g.area * g.u;
    const double fs = std::sqrt(dot(&s[FS], &s[FS])), mb = std::sqrt(dot(&s[MB], &s[MB])), mt = std::fabs(s[MT]);
    const double s_axial = tn0 / g.area, s_bend = beta[type] * mb * g.rbond / g.inertia;
    const double t_shear = fs / g.area, t_twist = beta[type] * mt * g.rbond / g.polar;
    const double sigma = s_axial + s_bend, tau = t_shear + t_twist;
    const double open = std::max(sigma, 0.0) / g.kn, slip = tau / g.ks;    // m
    const double delta = std::sqrt(open * open + slip * slip);
    if (s[DELTA0] == 0.0 && (sigma >= sf * sigma_t[type] || tau >= sf * cohesion[type] - s_axial * tan_phi[type])) {
      s[DELTA0] = std::max(delta, 1e-300);
      if (g.a < atom->nlocal) breaks->tally(FixCdemBreaks::N_DAMAGED, 1.0);
    }
    if (s[DELTA0] > 0.0) {
      if (delta > s[UMAX]) s[UMAX] = delta;
      const double x = (s[UMAX] - s[DELTA0]) / critical_opening(type, sf);
      const double d_old = s[DMG];
      s[DMG] = std::max(d_old, 1.0 - s[DELTA0] / s[UMAX] * softening_shape(law[type], std::min(x, 1.0)));
      const double psi0 = elastic_energy(g, std::max(tn0, 0.0), fs * fs, mb * mb, mt * mt);
      if (g.a < atom->nlocal) breaks->tally(FixCdemBreaks::E_SOFTENING, psi0 * (s[DMG] - d_old));
      if (x >= 1.0) {
        BondResponse r = cohesive_state(g, s, true);
        if (open >= slip)
          r.mode = (s_axial >= s_bend) ? TENSION : BENDING;
        else
          r.mode = (t_shear >= t_twist) ? SHEAR : TWISTING;
        return r;
      }
    }
  }
  return cohesive_state(g, s, eflag_either);
}

// ask the memory for what bond list entry n will need: its partner's motion and forces, and both copies
// of its state (the loop is bound by these loads, which fall on scattered particles)
void BondCdem::prefetch(int n) const
{
  const int i = neighbor->bondlist[n][0], j = neighbor->bondlist[n][1];
  __builtin_prefetch(atom->x[j]);
  __builtin_prefetch(atom->v[j]);
  __builtin_prefetch(atom->omega[j]);
  __builtin_prefetch(atom->f[j], 1);
  __builtin_prefetch(atom->torque[j], 1);
  __builtin_prefetch(&atom->tag[j]);
  __builtin_prefetch(&atom->radius[j]);
  __builtin_prefetch(&atom->rmass[j]);
  double **state = history();
  const int mi = slot_cache[2 * n], mj = slot_cache[2 * n + 1];
  if (mi >= 0) {
    __builtin_prefetch(&state[i][mi * NHIST], 1);
    __builtin_prefetch(&state[i][mi * NHIST + NHIST - 1], 1);
  }
  if (mj >= 0) {
    __builtin_prefetch(&state[j][mj * NHIST], 1);
    __builtin_prefetch(&state[j][mj * NHIST + NHIST - 1], 1);
  }
}

void BondCdem::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  tagint *tag = atom->tag;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  if (neighbor->lastcall != cache_lastcall) rebuild_slot_cache();
  bool cached = true;    // until a break shifts slots this step

  for (int n = 0; n < nbondlist; n++) {
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    // the lower id is particle a: both ranks of a bond across a boundary do the same arithmetic
    int a = bondlist[n][0], b = bondlist[n][1];
    if (tag[a] > tag[b]) std::swap(a, b);
    if (cached && n + PREFETCH_AHEAD < nbondlist) prefetch(n + PREFETCH_AHEAD);
    double *ha, *hb;
    bond_state(n, a, b, cached, ha, hb);
    // read the copy on the particle the bond list came from: the list walks its particles in memory
    // order, so that copy is the one the cache already holds
    const double *src = (bondlist[n][0] == a) ? (ha ? ha : hb) : (hb ? hb : ha);
    double s[NHIST];
    for (int k = 0; k < NHIST; k++) s[k] = src[k];

    BondGeometry g;
    bond_geometry(a, b, type, s, g);
    const double umax_old = s[UMAX];
    if (g.advance) increment(g, s);

    BondResponse r;
    switch (model[type]) {
      case PARALLEL: r = parallel_law(g, s); break;
      case HENTZ: r = hentz_law(g, s, umax_old); break;
      case COHESIVE: r = cohesive_law(g, s); break;
      default: r = steel_law(g, s); break;
    }

    if (r.mode) {
      break_bond(n, g, s, r);
      cached = false;    // slots moved: look them up for the rest of this step
      continue;
    }
    for (int k = 0; k < NHIST; k++) {
      if (ha) ha[k] = s[k];
      if (hb) hb[k] = s[k];
    }
    apply_forces(g, s, r);
  }
}

double BondCdem::single(int type, double rsq, int i, int j, double &fforce)
{
  // what compute bond/local asks for: the elastic energy the bond holds (normal, shear and moment
  // springs, from its stored state) and the normal force / distance (tension pulls: negative)
  fforce = 0.0;
  if (type <= 0) return 0.0;
  int m;
  double *h = slot(i, atom->tag[j], m);
  if (!h) h = slot(j, atom->tag[i], m);
  if (!h || h[R0] == 0.0) return 0.0;
  const double dist = std::sqrt(rsq);
  BondGeometry g;
  section(type, atom->radius[i], atom->radius[j], h[R0], g);
  g.u = dist - h[R0];
  const double fs2 = dot(&h[FS], &h[FS]), mb2 = dot(&h[MB], &h[MB]), mt2 = h[MT] * h[MT];
  double tn, energy;
  svector[0] = 0.0;
  if (model[type] == COHESIVE) {
    const BondResponse r = cohesive_state(g, h, true);
    tn = r.tn;
    energy = r.energy;
    svector[0] = h[DMG];
  } else if (model[type] == HENTZ) {
    const HentzLimits hz = hentz_limits(g, strength(type, atom->tag[i], atom->tag[j]));
    tn = hentz_force(g, h[UMAX], hz);
    energy = hentz_energy(g, tn, fs2);
  } else {
    double du;
    tn = (model[type] == STEEL) ? steel_axial(g, h, du) : g.kn * g.area * g.u;
    energy = elastic_energy(g, tn, fs2, mb2, mt2);
  }
  fforce = -tn / dist;
  return energy;
}

void BondCdem::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  const int np1 = atom->nbondtypes + 1;
  fwrite(&model[1], sizeof(int), np1 - 1, fp);
  fwrite(&law[1], sizeof(int), np1 - 1, fp);
  for (double *arr : {emod, krat, lambda, sigma_t, cohesion, tan_phi, beta, zeta, softening, scatter, seed})
    fwrite(&arr[1], sizeof(double), np1 - 1, fp);
}

void BondCdem::read_restart(FILE *fp)
{
  read_restart_settings(fp);
  allocate();
  const int nt = atom->nbondtypes;
  if (comm->me == 0) {
    utils::sfread(FLERR, &model[1], sizeof(int), nt, fp, nullptr, error);
    utils::sfread(FLERR, &law[1], sizeof(int), nt, fp, nullptr, error);
    for (double *arr : {emod, krat, lambda, sigma_t, cohesion, tan_phi, beta, zeta, softening, scatter, seed})
      utils::sfread(FLERR, &arr[1], sizeof(double), nt, fp, nullptr, error);
  }
  MPI_Bcast(&model[1], nt, MPI_INT, 0, world);
  MPI_Bcast(&law[1], nt, MPI_INT, 0, world);
  for (double *arr : {emod, krat, lambda, sigma_t, cohesion, tan_phi, beta, zeta, softening, scatter, seed})
    MPI_Bcast(&arr[1], nt, MPI_DOUBLE, 0, world);
  for (int i = 1; i <= nt; i++) setflag[i] = 1;
}

void BondCdem::write_restart_settings(FILE *fp)
{
  int len = static_cast<int>(hist_name.size()) + 1;
  fwrite(&len, sizeof(int), 1, fp);
  fwrite(hist_name.c_str(), sizeof(char), len, fp);
}

void BondCdem::read_restart_settings(FILE *fp)
{
  int len = 0;
  if (comm->me == 0) utils::sfread(FLERR, &len, sizeof(int), 1, fp, nullptr, error);
  MPI_Bcast(&len, 1, MPI_INT, 0, world);
  std::string buf(len, '\0');
  if (comm->me == 0) utils::sfread(FLERR, buf.data(), sizeof(char), len, fp, nullptr, error);
  MPI_Bcast(buf.data(), len, MPI_CHAR, 0, world);
  hist_name = buf.c_str();
}
