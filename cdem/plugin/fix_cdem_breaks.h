/* Break records and energy totals of the cdem bond style (bond_cdem.h).

   fix ID group cdem/bond/breaks N

   Local array (published every N steps, for `dump local N ... f_ID[*]`), one row per bond broken
   since the previous publication, columns:
     1 id1  2 id2  3 step  4-6 x y z (m, contact point at breakage)  7-9 xref yref zref (m, at bonding)
     10 mode (1 tension, 2 shear, 3 bending, 4 twisting)  11 normal force (N, tension positive)
     12 |shear force| (N)  13 |bending moment| (N m)  14 |twisting moment| (N m)
     15 elastic energy the bond held when it broke (J)
   Global vector (sums over all ranks, cumulative since the fix was defined, kept in restart files; summed
   in one reduction at the first request after a force computation, when bonds may have broken):
     1 bonds broken  2-5 broken in tension, shear, bending, twisting
     6 energy released at breakage (J)  7 energy dissipated by softening (J)
     8 energy dissipated by the bond dashpots (J)  9 plastic work of the steel bonds (J)
     10 bonds that began to soften (cohesive model: micro-cracks, broken or not)
*/

#ifndef CDEM_FIX_BREAKS_H
#define CDEM_FIX_BREAKS_H

#include "fix.h"

#include <vector>

namespace LAMMPS_NS {

class FixCdemBreaks : public Fix {
 public:
  static constexpr int NCOLS = 15;
  enum Total { N_BROKEN = 0, N_TENSION, N_SHEAR, N_BENDING, N_TWISTING, E_RELEASED, E_SOFTENING,
               E_DASHPOT, E_PLASTIC, N_DAMAGED, NTOTALS };

  FixCdemBreaks(class LAMMPS *, int, char **);
  ~FixCdemBreaks() override;
  int setmask() override;
  void setup(int) override;
  void post_force(int) override;
  void end_of_step() override;
  double compute_vector(int) override;
  void write_restart(FILE *) override;
  void restart(char *) override;
  double memory_usage() override;

  // called by the bond style on the rank that owns the bond's first atom (lower id)
  void add_break(const double *row);
  void tally(int which, double value) { totals[which] += value; }

 private:
  std::vector<double> pending;    // rows broken since the last publication, NCOLS each
  int nmax_published;
  double totals[NTOTALS];         // this rank's share
  double summed[NTOTALS];         // the sums over the ranks, one reduction for the whole vector
  bool summed_valid;              // false once forces were computed again (on every rank alike)
};

}    // namespace LAMMPS_NS

#endif
