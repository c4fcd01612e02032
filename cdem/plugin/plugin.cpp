/* Registers bond style cdem, fixes cdem/bond/breaks, cdem/mean and cdem/occasional, compute cdem/power and command cdem_ghosts with LAMMPS' plugin loader (`plugin load`).
   The registration record follows the documented plugin interface of LAMMPS' PLUGIN package. The lammps
   wheel ships the headers of the library interface and the base classes, not the PLUGIN package's
   lammpsplugin.h, so its record type (lammpsplugin_t) is declared here
   as that header declares it. */

#include "bond_cdem.h"
#include "command_cdem_ghosts.h"
#include "compute_cdem_power.h"
#include "fix_cdem_breaks.h"
#include "fix_cdem_mean.h"
#include "fix_cdem_occasional.h"
#include "lammps.h"

using namespace LAMMPS_NS;

extern "C" {
typedef void *(lammpsplugin_factory1) (void *);
typedef void *(lammpsplugin_factory2) (void *, int, char **);
typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;
typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
}

static Bond *bond_creator(LAMMPS *lmp)
{
  return new BondCdem(lmp);
}

static Fix *mean_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new FixCdemMean(lmp, narg, arg);
}

static Compute *compute_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new ComputeCdemPower(lmp, narg, arg);
}

static Fix *occasional_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new FixCdemOccasional(lmp, narg, arg);
}

static Command *ghosts_creator(LAMMPS *lmp)
{
  return new CommandCdemGhosts(lmp);
}

static Fix *fix_creator(LAMMPS *lmp, int narg, char **arg)
{
  return new FixCdemBreaks(lmp, narg, arg);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  auto reg = (lammpsplugin_regfunc) regfunc;
  lammpsplugin_t plugin;
  plugin.version = static_cast<LAMMPS *>(lmp)->version;
  plugin.handle = handle;
  plugin.author = "cdem";

  plugin.style = "bond";
  plugin.name = "cdem";
  plugin.info = "parallel bond and Hentz cohesive law for concrete";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &bond_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "fix";
  plugin.name = "cdem/bond/breaks";
  plugin.info = "break records and energy totals of bond style cdem";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &fix_creator;
  (*reg)(&plugin, lmp);

  plugin.name = "cdem/mean";
  plugin.info = "means over time of variables, without the energy and virial on the sampled steps";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &mean_creator;
  (*reg)(&plugin, lmp);

  plugin.name = "cdem/occasional";
  plugin.info = "builds the occasional neighbour lists at setup (a resumed bpm run's first chunk)";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &occasional_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "compute";
  plugin.name = "cdem/power";
  plugin.info = "the energy budget's wall, local damping and gravity powers";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &compute_creator;
  (*reg)(&plugin, lmp);

  plugin.style = "command";
  plugin.name = "cdem_ghosts";
  plugin.info = "forward communication of the ghost atoms' positions and velocities before a sample";
  plugin.creator.v1 = (lammpsplugin_factory1 *) &ghosts_creator;
  (*reg)(&plugin, lmp);
}
