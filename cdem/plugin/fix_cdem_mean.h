/* Means over time of equal-style variables and global compute vector elements, sampled as fix ave/time
   samples them (its default mode: one mean per window, nothing written), but without scheduling the
   engine's energy and virial computes on the sampled steps.

   fix ID group cdem/mean Nevery Nrepeat Nfreq value1 [value2 ...]

   value: v_name (an equal-style variable) or c_ID[k] (element k of compute ID's global vector).
   Every Nfreq steps the global vector holds the means of the Nrepeat samples taken Nevery steps apart
   that end on that step. fix ave/time asks the engine for the energy and the virial on every step it
   samples (so that a value it averages may use them): sampling every step that way costs the bond and
   pair styles their energy and virial tallies, and the per-atom virial when a compute stress/atom is
   defined. The values averaged here use neither.
*/

#ifndef CDEM_FIX_MEAN_H
#define CDEM_FIX_MEAN_H

#include "fix.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class FixCdemMean : public Fix {
 public:
  FixCdemMean(class LAMMPS *, int, char **);
  ~FixCdemMean() override;
  int setmask() override;
  void init() override;
  void setup(int) override;
  void end_of_step() override;
  double compute_vector(int) override;

 private:
  struct Value {
    bool variable;       // v_name, else c_ID[k]
    std::string name;
    int index;           // the variable's index, or k - 1
    class Compute *compute;
  };
  std::vector<Value> values;
  int nrepeat, nfreq, irepeat;
  bigint nvalid, nvalid_last;
  std::vector<double> sums, means;

  bigint next_valid() const;
  double sample(Value &v);
};

}    // namespace LAMMPS_NS

#endif
