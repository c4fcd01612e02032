/* The energy budget's powers (W) that the engine does not tally, summed over the group's particles.

   compute ID group cdem/power gamma g g_damped wall1 [wall2 ...]

   gamma     the Cundall local damping coefficient of fix damping/cundall (0 <= gamma < 1)
   g         gravity (m/s^2, acting along -z; 0: none)
   g_damped  gravity the damping fix also damps (m/s^2: g when fix gravity comes before the damping fix,
             else 0): the damped force is f - m g_damped
   wall      IDs of fix wall/gran/region ... contacts (per-atom columns 2-4 the force on the particle,
             5-7 the contact point)

   Global vector (extensive, sums over all ranks):
     1 power the walls' contact forces deliver to the particles: F.v + ((c - x) x F).omega
     2 power dissipated by Cundall damping: gamma sum_k s_k f_k v_k / (1 - gamma s_k), per force and
       torque component, s_k the sign of f_k times the half-step velocity v_k - dt f_k / (2 m_k) it saw
       (m_k the mass, or 2/5 m r^2 for the torques), f_k the damped force, v_k the full-step velocity
     3 power of gravity: -m g v_z
   Evaluated only on the steps a consumer (fix ave/time) asks for it.
*/

#ifndef CDEM_COMPUTE_POWER_H
#define CDEM_COMPUTE_POWER_H

#include "compute.h"

#include <string>
#include <vector>

namespace LAMMPS_NS {

class ComputeCdemPower : public Compute {
 public:
  ComputeCdemPower(class LAMMPS *, int, char **);
  ~ComputeCdemPower() override;
  void init() override;
  void compute_vector() override;

 private:
  double gamma, gravity, gravity_damped;
  std::vector<std::string> wall_ids;
  std::vector<class Fix *> walls;
};

}    // namespace LAMMPS_NS

#endif
