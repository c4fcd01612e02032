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

using namespace LAMMPS_NS;

namespace {
constexpr double PI = 3.14159265358979323846;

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
    lambda(nullptr), sigma_t(nullptr), cohesion(nullptr), tan_phi(nullptr), beta(nullptr), scatter(nullptr), seed(nullptr),
    zeta(nullptr), softening(nullptr), slot_cache(nullptr), nmax_cache(0), cache_lastcall(-1)
{
  partial_flag = 1;
  writedata = 0;
}

BondCdem::~BondCdem()
{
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
  if (narg != 13)
    error->all(FLERR, "bond_coeff cdem: need T model E krat lambda sigma_t c phi beta zeta softening cv seed, got {} values", narg);
  if (!allocated) allocate();
  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);

  int m_model = utils::inumeric(FLERR, arg[1], false, lmp);
  double v[11];
  for (int k = 0; k < 11; k++) v[k] = utils::numeric(FLERR, arg[2 + k], false, lmp);
  if (m_model != PARALLEL && m_model != HENTZ && m_model != STEEL)
    error->all(FLERR, "bond_coeff cdem: model must be 1 (parallel bond), 2 (Hentz) or 3 (steel), got {}", m_model);
  if (v[0] <= 0.0) error->all(FLERR, "bond_coeff cdem: E must be > 0, got {}", v[0]);
  if (v[1] <= 0.0) error->all(FLERR, "bond_coeff cdem: krat must be > 0, got {}", v[1]);
  if (v[2] <= 0.0) error->all(FLERR, "bond_coeff cdem: lambda must be > 0, got {}", v[2]);
  if (v[3] <= 0.0 || v[4] <= 0.0) error->all(FLERR, "bond_coeff cdem: sigma_t and c must be > 0");
  if (v[5] < 0.0 || v[5] >= 90.0) error->all(FLERR, "bond_coeff cdem: phi must be in [0, 90) degrees, got {}", v[5]);
  if (v[6] < 0.0 || v[6] > 1.0) error->all(FLERR, "bond_coeff cdem: beta must be in [0, 1], got {}", v[6]);
  if (v[7] < 0.0 || v[7] >= 1.0) error->all(FLERR, "bond_coeff cdem: zeta must be in [0, 1), got {}", v[7]);
  if (v[8] < 0.0) error->all(FLERR, "bond_coeff cdem: softening must be >= 0, got {}", v[8]);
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
    int a = bondlist[n][0], b = bondlist[n][1];
    if (tag[a] > tag[b]) std::swap(a, b);
    slot_cache[2 * n] = (a < nlocal) ? find_slot(a, tag[b]) : -1;
    slot_cache[2 * n + 1] = (b < nlocal) ? find_slot(b, tag[a]) : -1;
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

void BondCdem::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  double **x = atom->x, **v = atom->v, **f = atom->f;
  double **omega = atom->omega, **torque = atom->torque;
  double *radius = atom->radius, *rmass = atom->rmass;
  tagint *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  const double dt = update->dt;
  const bool advance = !update->setupflag;    // setup re-evaluates the last step: no increment
  if (neighbor->lastcall != cache_lastcall) rebuild_slot_cache();
  bool cached = true;    // until a break shifts slots this step
  double **state = history();

  for (int n = 0; n < nbondlist; n++) {
    const int type = bondlist[n][2];
    if (type <= 0) continue;
    // the lower id is particle a: both ranks of a bond across a boundary do the same arithmetic
    int a = bondlist[n][0], b = bondlist[n][1];
    if (tag[a] > tag[b]) std::swap(a, b);
    const int ma = cached ? slot_cache[2 * n] : ((a < nlocal) ? find_slot(a, tag[b]) : -1);
    const int mb = cached ? slot_cache[2 * n + 1] : ((b < nlocal) ? find_slot(b, tag[a]) : -1);
    double *ha = (ma >= 0) ? &state[a][ma * NHIST] : nullptr;
    double *hb = (mb >= 0) ? &state[b][mb * NHIST] : nullptr;
    double *h = ha ? ha : hb;
    if (!h) error->one(FLERR, "bond style cdem: no state stored for bond {}-{}", tag[a], tag[b]);
    double s[NHIST];
    for (int k = 0; k < NHIST; k++) s[k] = h[k];

    const double ra = radius[a], rb = radius[b];
    double del[3] = {x[b][0] - x[a][0], x[b][1] - x[a][1], x[b][2] - x[a][2]};
    const double dist = std::sqrt(dot(del, del));
    double nrm[3] = {del[0] / dist, del[1] / dist, del[2] / dist};
    const double la = ra + 0.5 * (dist - ra - rb);    // from a's centre to the bond's point
    double da[3] = {la * nrm[0], la * nrm[1], la * nrm[2]};
    double db[3] = {da[0] - del[0], da[1] - del[1], da[2] - del[2]};

    const double rbond = lambda[type] * std::min(ra, rb);
    const double area = PI * rbond * rbond;
    const double inertia = 0.25 * PI * rbond * rbond * rbond * rbond;
    const double polar = 2.0 * inertia;
    const bool steel = model[type] == STEEL;

    const bool first = s[R0] == 0.0;    // first sight of this bond: its reference state
    if (first) {
      s[R0] = dist;
      for (int k = 0; k < 3; k++) s[XREF + k] = x[a][k] + da[k];
    }
    const double kn = emod[type] / (steel ? s[R0] : ra + rb);    // Pa/m
    const double ks = kn / krat[type];
    if (first) {
      const double meff = rmass[a] * rmass[b] / (rmass[a] + rmass[b]);
      s[GN] = 2.0 * zeta[type] * std::sqrt(meff * kn * area);
    }
    const double u = dist - s[R0];    // opening, m

    double vrel[3], wa[3], wb[3];
    cross(omega[a], da, wa);
    cross(omega[b], db, wb);
    for (int k = 0; k < 3; k++) vrel[k] = (v[b][k] + wb[k]) - (v[a][k] + wa[k]);
    const double vn = dot(vrel, nrm);

    double *fs = &s[FS], *mbv = &s[MB];
    double umax_old = s[UMAX];
    if (advance) {
      const double spin = 0.5 * dt * (dot(omega[a], nrm) + dot(omega[b], nrm));
      follow_plane(fs, nrm, spin);
      follow_plane(mbv, nrm, spin);
      for (int k = 0; k < 3; k++) fs[k] -= ks * area * dt * (vrel[k] - vn * nrm[k]);
      if (model[type] != HENTZ) {
        double wrel[3] = {omega[b][0] - omega[a][0], omega[b][1] - omega[a][1], omega[b][2] - omega[a][2]};
        const double wt = dot(wrel, nrm);
        for (int k = 0; k < 3; k++) mbv[k] -= kn * inertia * dt * (wrel[k] - wt * nrm[k]);
        s[MT] -= ks * polar * dt * wt;
      }
      if (!steel && u > s[UMAX]) s[UMAX] = u;
    }

    // normal force (tension positive), stored energy and the strength check (this bond's strengths)
    const double sf = strength_factor(tag[a], tag[b], scatter[type], seed[type]);
    double tn, energy;
    double fs_mag = std::sqrt(dot(fs, fs));
    int mode = 0;
    double mb_mag = 0.0, mt_mag = 0.0;
    if (steel) {
      // elastic-perfectly plastic: return each force and moment to its yield surface, tally the work
      const double fy = sigma_t[type], ty = cohesion[type];
      const double r3 = rbond * rbond * rbond;
      tn = kn * area * (u - s[UMAX]);
      double plastic = 0.0;
      if (std::fabs(tn) > fy * area) {
        const double cap = std::copysign(fy * area, tn);
        const double du = (tn - cap) / (kn * area);    // plastic elongation this step
        if (advance) {
          s[UMAX] += du;
          plastic += std::fabs(cap * du);
        }
        tn = cap;
      }
      if (advance) {
        plastic += fy * 4.0 / 3.0 * r3 * clip(mbv, 3, fy * 4.0 / 3.0 * r3) / (kn * inertia);
        plastic += ty * area * clip(fs, 3, ty * area) / (ks * area);
        plastic += ty * 2.0 / 3.0 * PI * r3 * clip(&s[MT], 1, ty * 2.0 / 3.0 * PI * r3) / (ks * polar);
        if (a < nlocal) breaks->tally(FixCdemBreaks::E_PLASTIC, plastic);
      }
      fs_mag = std::sqrt(dot(fs, fs));
      mb_mag = std::sqrt(dot(mbv, mbv));
      mt_mag = std::fabs(s[MT]);
      energy = 0.5 * (tn * tn / (kn * area) + fs_mag * fs_mag / (ks * area) + mb_mag * mb_mag / (kn * inertia) +
                      mt_mag * mt_mag / (ks * polar));
      if (advance && u >= softening[type] * s[R0]) mode = TENSION;    // ductile fracture
    } else if (model[type] == PARALLEL) {
      tn = kn * area * u;
      mb_mag = std::sqrt(dot(mbv, mbv));
      mt_mag = std::fabs(s[MT]);
      energy = 0.5 * (tn * tn / (kn * area) + fs_mag * fs_mag / (ks * area) + mb_mag * mb_mag / (kn * inertia) +
                      mt_mag * mt_mag / (ks * polar));
      if (advance) {
        const double s_axial = tn / area, s_bend = beta[type] * mb_mag * rbond / inertia;
        const double t_shear = fs_mag / area, t_twist = beta[type] * mt_mag * rbond / polar;
        if (s_axial + s_bend >= sf * sigma_t[type])
          mode = (s_axial >= s_bend) ? TENSION : BENDING;
        else if (t_shear + t_twist >= sf * cohesion[type] - s_axial * tan_phi[type])
          mode = (t_shear >= t_twist) ? SHEAR : TWISTING;
      }
    } else {
      const double knf = kn * area, fmax = sf * sigma_t[type] * area;
      const double d_el = fmax / knf, d_max = (softening[type] + 1.0) * d_el;
      // at D_max the bond breaks with what it holds there: nothing after softening, all of its
      // elastic energy without (softening 0, D_max = the elastic limit)
      if (advance && s[UMAX] >= d_max) mode = TENSION;
      tn = hentz_normal(u, std::min(s[UMAX], d_max), knf, d_el, d_max, fmax);
      energy = 0.5 * (tn * u + fs_mag * fs_mag / (ks * area));
      if (advance && !mode && fs_mag >= sf * cohesion[type] * area - tn * tan_phi[type]) mode = SHEAR;
      if (advance && a < nlocal && s[UMAX] > umax_old)
        breaks->tally(FixCdemBreaks::E_SOFTENING, hentz_dissipated(std::min(s[UMAX], d_max), d_el, d_max, fmax) -
                                                  hentz_dissipated(umax_old, d_el, d_max, fmax));
    }

    if (mode) {
      if (a < nlocal) {
        double row[FixCdemBreaks::NCOLS] = {(double) tag[a], (double) tag[b], (double) update->ntimestep,
                                            x[a][0] + da[0], x[a][1] + da[1], x[a][2] + da[2],
                                            s[XREF], s[XREF + 1], s[XREF + 2], (double) mode, tn, fs_mag,
                                            mb_mag, mt_mag, energy};
        breaks->add_break(row);
        breaks->tally(FixCdemBreaks::N_BROKEN, 1.0);
        breaks->tally(FixCdemBreaks::N_BROKEN + mode, 1.0);
        breaks->tally(FixCdemBreaks::E_RELEASED, energy);
      }
      if (a < nlocal) remove_bond(a, tag[b]);
      if (b < nlocal) remove_bond(b, tag[a]);
      bondlist[n][2] = 0;
      cached = false;    // slots moved: look them up for the rest of this step, rebuild the cache next
      cache_lastcall = -1;
      continue;
    }

    for (int k = 0; k < NHIST; k++) {
      if (ha) ha[k] = s[k];
      if (hb) hb[k] = s[k];
    }

    // force on b (a gets the opposite), torques about each centre
    const double fn = -tn - s[GN] * vn;
    double fb[3], ta[3], tb[3];
    for (int k = 0; k < 3; k++) fb[k] = fn * nrm[k] + fs[k];
    cross(db, fb, tb);
    cross(da, fb, ta);    // torque on a is da x (-fb): subtracted below
    for (int k = 0; k < 3; k++) {
      const double moment = mbv[k] + s[MT] * nrm[k];
      tb[k] += moment;
      ta[k] = -ta[k] - moment;
    }
    if (advance && a < nlocal) breaks->tally(FixCdemBreaks::E_DASHPOT, s[GN] * vn * vn * dt);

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
    if (evflag) ev_tally_xyz(a, b, nlocal, newton_bond, energy, -fb[0], -fb[1], -fb[2], -del[0], -del[1], -del[2]);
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
  const double ra = atom->radius[i], rb = atom->radius[j];
  const double rbond = lambda[type] * std::min(ra, rb);
  const double area = PI * rbond * rbond, inertia = 0.25 * PI * rbond * rbond * rbond * rbond;
  const double kn = emod[type] / (model[type] == STEEL ? h[R0] : ra + rb), ks = kn / krat[type];
  const double u = dist - h[R0];
  const double fs2 = dot(&h[FS], &h[FS]);
  double tn = kn * area * u, energy;
  if (model[type] == STEEL) {
    const double cap = sigma_t[type] * area;
    tn = std::max(-cap, std::min(cap, kn * area * (u - h[UMAX])));
    energy = 0.5 * (tn * tn / (kn * area) + fs2 / (ks * area) + dot(&h[MB], &h[MB]) / (kn * inertia) +
                    h[MT] * h[MT] / (ks * 2.0 * inertia));
  } else if (model[type] == HENTZ) {
    const tagint ti = atom->tag[i], tj = atom->tag[j];
    const double sf = strength_factor(std::min(ti, tj), std::max(ti, tj), scatter[type], seed[type]);
    const double fmax = sf * sigma_t[type] * area, d_el = fmax / (kn * area);
    tn = hentz_normal(u, h[UMAX], kn * area, d_el, (softening[type] + 1.0) * d_el, fmax);
    energy = 0.5 * (tn * u + fs2 / (ks * area));
  } else {
    energy = 0.5 * (tn * tn / (kn * area) + fs2 / (ks * area) + dot(&h[MB], &h[MB]) / (kn * inertia) +
                    h[MT] * h[MT] / (ks * 2.0 * inertia));
  }
  fforce = -tn / dist;
  return energy;
}

void BondCdem::write_restart(FILE *fp)
{
  write_restart_settings(fp);
  const int np1 = atom->nbondtypes + 1;
  fwrite(&model[1], sizeof(int), np1 - 1, fp);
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
    for (double *arr : {emod, krat, lambda, sigma_t, cohesion, tan_phi, beta, zeta, softening, scatter, seed})
      utils::sfread(FLERR, &arr[1], sizeof(double), nt, fp, nullptr, error);
  }
  MPI_Bcast(&model[1], nt, MPI_INT, 0, world);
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
