#include "fix_cdem_mean.h"

#include "compute.h"
#include "error.h"
#include "input.h"
#include "modify.h"
#include "update.h"
#include "utils.h"
#include "variable.h"

#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;

FixCdemMean::FixCdemMean(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), irepeat(0), nvalid(-1), nvalid_last(-1)
{
  if (narg < 7) error->all(FLERR, "Illegal fix cdem/mean command: fix ID group cdem/mean Nevery Nrepeat Nfreq value1 [value2 ...]");
  nevery = utils::inumeric(FLERR, arg[3], false, lmp);
  nrepeat = utils::inumeric(FLERR, arg[4], false, lmp);
  nfreq = utils::inumeric(FLERR, arg[5], false, lmp);
  if (nevery <= 0 || nrepeat <= 0 || nfreq <= 0 || nfreq % nevery || (bigint) nrepeat * nevery > nfreq)
    error->all(FLERR, "fix cdem/mean: need Nevery, Nrepeat, Nfreq > 0, Nfreq a multiple of Nevery and Nrepeat x Nevery <= Nfreq; "
               "got {} {} {}", nevery, nrepeat, nfreq);
  for (int i = 6; i < narg; i++) {
    const std::string a = arg[i];
    Value v{false, "", 0, nullptr};
    if (utils::strmatch(a, "^v_")) {
      v.variable = true;
      v.name = a.substr(2);
    } else if (utils::strmatch(a, "^c_[^\\[]+\\[[0-9]+\\]$")) {
      const auto open = a.find('[');
      v.name = a.substr(2, open - 2);
      v.index = std::stoi(a.substr(open + 1, a.size() - open - 2)) - 1;
      if (v.index < 0) error->all(FLERR, "fix cdem/mean: {}: the index counts from 1", a);
    } else {
      error->all(FLERR, "fix cdem/mean: {}: give v_name or c_ID[k]", a);
    }
    values.push_back(v);
  }
  sums.assign(values.size(), 0.0);
  means.assign(values.size(), 0.0);

  vector_flag = 1;
  size_vector = static_cast<int>(values.size());
  global_freq = nfreq;
  extvector = 0;
  dynamic_group_allow = 1;
}

FixCdemMean::~FixCdemMean() = default;

int FixCdemMean::setmask()
{
  return END_OF_STEP;
}

void FixCdemMean::init()
{
  for (auto &v : values) {
    if (v.variable) {
      v.index = input->variable->find(v.name.c_str());
      if (v.index < 0) error->all(FLERR, "fix cdem/mean: no variable {}", v.name);
      if (!input->variable->equalstyle(v.index)) error->all(FLERR, "fix cdem/mean: variable {} is not equal-style", v.name);
    } else {
      v.compute = modify->get_compute_by_id(v.name);
      if (!v.compute) error->all(FLERR, "fix cdem/mean: no compute {}", v.name);
      if (!v.compute->vector_flag || v.index >= v.compute->size_vector)
        error->all(FLERR, "fix cdem/mean: compute {} has no global vector element {}", v.name, v.index + 1);
    }
  }
  // as fix ave/time: a new window when the last one cannot be completed
  if (nvalid < update->ntimestep) {
    irepeat = 0;
    nvalid = next_valid();
  }
}

void FixCdemMean::setup(int /*vflag*/)
{
  end_of_step();
}

// the first step to sample from now on: the start of the next window that ends on a multiple of Nfreq
// (this step itself when Nrepeat is 1 and it is one)
bigint FixCdemMean::next_valid() const
{
  const bigint step = update->ntimestep;
  bigint next = (step / nfreq) * nfreq + nfreq;
  if (next - nfreq == step && nrepeat == 1)
    next = step;
  else
    next -= (bigint) (nrepeat - 1) * nevery;
  if (next < step) next += nfreq;
  return next;
}

double FixCdemMean::sample(Value &v)
{
  if (v.variable) return input->variable->compute_equal(v.index);
  if (!(v.compute->invoked_flag & Compute::INVOKED_VECTOR)) {
    v.compute->compute_vector();
    v.compute->invoked_flag |= Compute::INVOKED_VECTOR;
  }
  return v.compute->vector[v.index];
}

void FixCdemMean::end_of_step()
{
  const bigint step = update->ntimestep;
  if (step < nvalid_last || step > nvalid) error->all(FLERR, "fix cdem/mean: the time step was reset during a window");
  if (step != nvalid) return;
  nvalid_last = nvalid;
  if (irepeat == 0)
    for (double &s : sums) s = 0.0;
  // the computes the values use are evaluated afresh on this step (as fix ave/time does); unlike it, the
  // computes that need the energy or the virial are not scheduled for the next sample
  modify->clearstep_compute();
  for (std::size_t i = 0; i < values.size(); i++) sums[i] += sample(values[i]);
  irepeat++;
  if (irepeat < nrepeat) {
    nvalid += nevery;
    return;
  }
  irepeat = 0;
  nvalid = step + nfreq - (bigint) (nrepeat - 1) * nevery;
  for (std::size_t i = 0; i < values.size(); i++) means[i] = sums[i] / nrepeat;
}

double FixCdemMean::compute_vector(int i)
{
  return means[i];
}
