#include "compute_cdem_power.h"

#include "atom.h"
#include "error.h"
#include "fix.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <mpi.h>

using namespace LAMMPS_NS;

ComputeCdemPower::ComputeCdemPower(LAMMPS *lmp, int narg, char **arg) : Compute(lmp, narg, arg)
{
  if (narg < 7) error->all(FLERR, "Illegal compute cdem/power command: compute ID group cdem/power gamma g g_damped wall1 [wall2 ...]");
  gamma = utils::numeric(FLERR, arg[3], false, lmp);
  gravity = utils::numeric(FLERR, arg[4], false, lmp);
  gravity_damped = utils::numeric(FLERR, arg[5], false, lmp);
  if (gamma < 0.0 || gamma >= 1.0) error->all(FLERR, "compute cdem/power: gamma must be in [0, 1), got {}", gamma);
  for (int i = 6; i < narg; i++) wall_ids.emplace_back(arg[i]);

  vector_flag = 1;
  size_vector = 3;
  extvector = 1;
  vector = new double[3];
}

ComputeCdemPower::~ComputeCdemPower()
{
  delete[] vector;
}

void ComputeCdemPower::init()
{
  if (!atom->rmass_flag || !atom->radius_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "compute cdem/power needs per-atom rmass, radius, omega and torque");
  walls.clear();
  for (const auto &id : wall_ids) {
    Fix *fix = modify->get_fix_by_id(id);
    if (!fix) error->all(FLERR, "compute cdem/power: no fix with ID {}", id);
    if (!fix->peratom_flag || fix->size_peratom_cols < 7)
      error->all(FLERR, "compute cdem/power: fix {} has no per-atom contact array (fix wall/gran/region ... contacts)", id);
    walls.push_back(fix);
  }
}

void ComputeCdemPower::compute_vector()
{
  invoked_vector = update->ntimestep;
  double **x = atom->x, **v = atom->v, **f = atom->f, **omega = atom->omega, **torque = atom->torque;
  const double *rmass = atom->rmass, *radius = atom->radius;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double dt = update->dt;
  for (Fix *w : walls)
    if (update->ntimestep % w->peratom_freq)
      error->all(FLERR, "compute cdem/power: fix {} is not current on step {}", w->id, update->ntimestep);

  // sums in the order the deck formulas of the energy budget use (one particle after the other)
  double local[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    double p_in = 0.0;
    for (Fix *w : walls) {
      const double *c = w->array_atom[i];
      const double fx = c[1], fy = c[2], fz = c[3];
      const double rx = c[4] - x[i][0], ry = c[5] - x[i][1], rz = c[6] - x[i][2];
      p_in += fx * v[i][0];
      p_in += fy * v[i][1];
      p_in += fz * v[i][2];
      p_in += (ry * fz - rz * fy) * omega[i][0];
      p_in += (rz * fx - rx * fz) * omega[i][1];
      p_in += (rx * fy - ry * fx) * omega[i][2];
    }
    const double m = rmass[i];
    const double inertia = 0.4 * m * (radius[i] * radius[i]);
    const double damped[6] = {f[i][0], f[i][1], f[i][2] + m * gravity_damped, torque[i][0], torque[i][1], torque[i][2]};
    const double total[6] = {f[i][0], f[i][1], f[i][2], torque[i][0], torque[i][1], torque[i][2]};
    const double vel[6] = {v[i][0], v[i][1], v[i][2], omega[i][0], omega[i][1], omega[i][2]};
    double p_damp = 0.0;
    for (int k = 0; k < 6; k++) {
      const double mk = (k < 3) ? m : inertia;
      const double s = (damped[k] * (vel[k] - 0.5 * dt * total[k] / mk) >= 0.0) ? 1.0 : -1.0;
      p_damp += s * damped[k] * vel[k] / (1.0 - gamma * s);
    }
    local[0] += p_in;
    local[1] += gamma * p_damp;
    local[2] += -m * gravity * v[i][2];
  }
  MPI_Allreduce(local, vector, 3, MPI_DOUBLE, MPI_SUM, world);
}
