/* Bonds of concrete DEM: PFC's linear parallel bond and Hentz's cohesive law with softening.

   bond_style cdem HIST_NAME
   bond_coeff T model E krat lambda sigma_t c phi beta zeta softening

   HIST_NAME: a per-atom double array (fix property/atom d2_HIST_NAME, at least
   bond_per_atom x NHIST columns) holding each bond's state on both atoms (newton_bond off) or on the
   atom that stores the bond; it travels with the atoms between ranks and is kept in restart files.

   Per type: model 1 = parallel bond, 2 = Hentz; E (Pa) bond modulus, krat = kn/ks, lambda: bond
   radius R = lambda min(Ra, Rb); sigma_t (Pa) tensile strength; c (Pa) cohesion; phi (deg) friction
   angle; beta moment-contribution factor (parallel bond); zeta normal dashpot, fraction of critical;
   softening: Hentz's softening factor (D_max = D_eq + (softening + 1) F_max / K_n).

   model 3 = steel, elastic-perfectly plastic: sigma_t is the yield stress f_y, c the shear yield stress,
   softening the fracture strain (the bond breaks, in tension, when its elongation over its rest length
   reaches it); phi and beta are not used. Its springs use the bond's rest length L0 (the centre distance
   when it was first seen, not Ra + Rb: bar spheres overlap): kn = E / L0. The axial force is capped at
   f_y A in tension and compression (a plastic elongation is kept), the bending moment at the plastic
   moment f_y 4 R^3 / 3 of a solid circle, the shear force at c A and the twisting moment at c 2 pi R^3 / 3;
   the work beyond each cap is tallied as plastic work.

   Geometry from the two spheres' radii: A = pi R^2, I = pi R^4 / 4, J = 2 I, L = Ra + Rb,
   kn = E / L (Pa/m), ks = kn / krat. The bond acts between the two spheres' surfaces at the point of
   eq. x = x_a + (Ra + (D - Ra - Rb) / 2) n; shear force and moments are built incrementally. SI units.
*/

#ifndef CDEM_BOND_CDEM_H
#define CDEM_BOND_CDEM_H

#include "bond.h"

#include <string>

namespace LAMMPS_NS {

class FixCdemBreaks;

class BondCdem : public Bond {
 public:
  // bond state, per bond slot of an atom
  // UMAX: largest opening (Hentz), plastic elongation (steel)
  enum Slot { R0 = 0, FS = 1, MB = 4, MT = 7, UMAX = 8, GN = 9, XREF = 10, NHIST = 13 };
  enum Model { PARALLEL = 1, HENTZ = 2, STEEL = 3 };
  enum Mode { TENSION = 1, SHEAR = 2, BENDING = 3, TWISTING = 4 };

  BondCdem(class LAMMPS *);
  ~BondCdem() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_distance(int) override { return 0.0; }
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_restart_settings(FILE *) override;
  void read_restart_settings(FILE *) override;
  double single(int, double, int, int, double &) override;

 protected:
  std::string hist_name;
  int hist_index;
  FixCdemBreaks *breaks;

  int *model;
  double *emod, *krat, *lambda, *sigma_t, *cohesion, *tan_phi, *beta, *zeta, *softening;
  double *scatter, *seed;    // coefficient of variation of the bond strengths, and the seed of their draw

  // slot of each bondlist entry's bond on its two particles (-1: ghost), valid for one neighbor list
  int *slot_cache;
  int nmax_cache;
  bigint cache_lastcall;

  // one bond at this step: its particles (a: the lower id), its section, springs and motion
  struct BondGeometry {
    int a, b, type;
    double del[3], dist, nrm[3];          // centre a to centre b (m), its length (m), its direction
    double da[3], db[3];                  // each centre to the bond's point (m)
    double rbond, area, inertia, polar;   // bond radius (m), A (m^2), I and J (m^4)
    double kn, ks;                        // normal and shear stiffness (Pa/m)
    double u;                             // opening, distance minus rest length (m)
    double vrel[3], vn;                   // velocity of b's bond point relative to a's (m/s), its normal part
    bool advance;                         // false in setup: the last step re-evaluated, no increment
  };
  // a force law's answer: normal force (N, tension positive), elastic energy held (J), break mode
  // (0: holds), and the shear force (N), bending and twisting moments (N m) it carries
  struct BondResponse {
    double tn, energy;
    int mode;
    double fs_mag, mb_mag, mt_mag;
  };
  // Hentz's normal law for one bond: K_n A (N/m), F_max (N), the openings (m) at F_max and at breakage
  struct HentzLimits {
    double knf, fmax, d_el, d_max;
  };

  void allocate();
  double **history() const;
  double *slot(int i, tagint partner, int &m) const;
  int find_slot(int i, tagint partner) const;
  void rebuild_slot_cache();
  void remove_bond(int i, tagint partner);

  // shared geometry, kinematics and bookkeeping
  void bond_state(int n, int a, int b, bool cached, double *&ha, double *&hb) const;
  void section(int type, double ra, double rb, double r0, BondGeometry &g) const;
  void bond_geometry(int a, int b, int type, double *s, BondGeometry &g) const;
  void increment(const BondGeometry &g, double *s) const;
  void apply_forces(const BondGeometry &g, const double *s, const BondResponse &r);
  void break_bond(int n, const BondGeometry &g, const double *s, const BondResponse &r);

  // the three force laws with their strength checks, and their elastic parts
  double strength(int type, tagint ti, tagint tj) const;
  double elastic_energy(const BondGeometry &g, double tn, double fs2, double mb2, double mt2) const;
  BondResponse parallel_law(const BondGeometry &g, const double *s) const;
  HentzLimits hentz_limits(const BondGeometry &g, double sf) const;
  double hentz_force(const BondGeometry &g, double umax, const HentzLimits &hz) const;
  double hentz_energy(const BondGeometry &g, double tn, double fs2) const;
  BondResponse hentz_law(const BondGeometry &g, const double *s, double umax_old);
  double steel_axial(const BondGeometry &g, const double *s, double &du) const;
  BondResponse steel_law(const BondGeometry &g, double *s);
};

}    // namespace LAMMPS_NS

#endif
