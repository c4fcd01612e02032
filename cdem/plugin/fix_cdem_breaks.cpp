#include "fix_cdem_breaks.h"

#include "comm.h"
#include "error.h"
#include "memory.h"
#include "update.h"
#include "utils.h"

#include <cstring>
#include <mpi.h>

using namespace LAMMPS_NS;
using namespace FixConst;

FixCdemBreaks::FixCdemBreaks(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), nmax_published(0), summed_valid(false)
{
  if (narg != 4) error->all(FLERR, "Illegal fix cdem/bond/breaks command: fix ID group cdem/bond/breaks N");
  nevery = utils::inumeric(FLERR, arg[3], false, lmp);
  if (nevery <= 0) error->all(FLERR, "fix cdem/bond/breaks: N must be > 0, got {}", nevery);

  local_flag = 1;
  size_local_cols = NCOLS;
  size_local_rows = 0;
  local_freq = nevery;
  array_local = nullptr;

  vector_flag = 1;
  size_vector = NTOTALS;
  global_freq = 1;
  extvector = 1;
  restart_global = 1;

  for (double &t : totals) t = 0.0;
  for (double &t : summed) t = 0.0;
}

FixCdemBreaks::~FixCdemBreaks()
{
  memory->destroy(array_local);
}

int FixCdemBreaks::setmask()
{
  return POST_FORCE | END_OF_STEP;
}

// the totals change only where the bond style computes forces: after that, on every rank at once, the
// sums are stale (setup computes forces too)
void FixCdemBreaks::setup(int)
{
  summed_valid = false;
}

void FixCdemBreaks::post_force(int)
{
  summed_valid = false;
}

void FixCdemBreaks::add_break(const double *row)
{
  pending.insert(pending.end(), row, row + NCOLS);
}

void FixCdemBreaks::end_of_step()
{
  // called every nevery steps: what broke since the last call becomes the local array
  int n = static_cast<int>(pending.size() / NCOLS);
  if (n > nmax_published) {
    memory->destroy(array_local);
    nmax_published = n;
    memory->create(array_local, nmax_published, NCOLS, "cdem/bond/breaks:array_local");
  }
  for (int i = 0; i < n; i++)
    for (int k = 0; k < NCOLS; k++) array_local[i][k] = pending[i * NCOLS + k];
  size_local_rows = n;
  pending.clear();
}

double FixCdemBreaks::compute_vector(int i)
{
  // every rank asks for the same elements in the same order (thermo, variables), so every rank
  // reduces here together
  if (!summed_valid) {
    MPI_Allreduce(totals, summed, NTOTALS, MPI_DOUBLE, MPI_SUM, world);
    summed_valid = true;
  }
  return summed[i];
}

void FixCdemBreaks::write_restart(FILE *fp)
{
  double all[NTOTALS];
  MPI_Allreduce(totals, all, NTOTALS, MPI_DOUBLE, MPI_SUM, world);
  if (comm->me == 0) {
    int size = NTOTALS * sizeof(double);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(all, sizeof(double), NTOTALS, fp);
  }
}

void FixCdemBreaks::restart(char *buf)
{
  // the whole sum goes to rank 0, the other ranks start from zero: the global sums carry on
  auto *list = reinterpret_cast<double *>(buf);
  for (int k = 0; k < NTOTALS; k++) totals[k] = (comm->me == 0) ? list[k] : 0.0;
  summed_valid = false;
}

double FixCdemBreaks::memory_usage()
{
  return (pending.capacity() + (double) nmax_published * NCOLS) * sizeof(double);
}
