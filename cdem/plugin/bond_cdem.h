/* Bonds of concrete DEM: PFC's linear parallel bond, Hentz's cohesive law, steel, and a softening
   (cohesive) parallel bond with one damage variable.

   bond_style cdem HIST_NAME
   bond_coeff T model E krat lambda sigma_t c phi beta zeta softening cv seed law

   HIST_NAME: a per-atom double array (fix property/atom d2_HIST_NAME, at least
   bond_per_atom x NHIST columns) holding each bond's state on both atoms (newton_bond off) or on the
   atom that stores the bond; it travels with the atoms between ranks and is kept in restart files.

   Per type: model 1 = parallel bond, 2 = Hentz; E (Pa) bond modulus, krat = kn/ks, lambda: bond
   radius R = lambda min(Ra, Rb); sigma_t (Pa) tensile strength; c (Pa) cohesion; phi (deg) friction
   angle; beta moment-contribution factor (parallel bond); zeta normal dashpot, fraction of critical;
   softening: Hentz's softening factor (D_max = D_eq + (softening + 1) F_max / K_n); cv, seed: the scatter of
   the bond strengths (coefficient of variation) and its seed; law: the cohesive model's softening law (0 for
   the other models).

   model 3 = steel, elastic-perfectly plastic: sigma_t is the yield stress f_y, c the shear yield stress,
   softening the fracture strain (the bond breaks, in tension, when its elongation over its rest length
   reaches it); phi and beta are not used. Its springs use the bond's rest length L0 (the centre distance
   when it was first seen, not Ra + Rb: bar spheres overlap): kn = E / L0. The axial force is capped at
   f_y A in tension and compression (a plastic elongation is kept), the bending moment at the plastic
   moment f_y 4 R^3 / 3 of a solid circle, the shear force at c A and the twisting moment at c 2 pi R^3 / 3;
   the work beyond each cap is tallied as plastic work.

   model 4 = cohesive: the parallel bond's springs and strength check (moment factor beta), after which the
   bond softens instead of breaking. One damage variable D (0 intact, 1 separated) scales the bond's tensile
   normal force, shear force and moments; a compressive normal force is never damaged (the crack closes).
   D grows with the bond's largest effective separation delta = sqrt(<sigma>^2 / kn^2 + tau^2 / ks^2), the
   extreme-fibre stresses sigma = F_n/A + beta |M_b| R/I and tau = |F_s|/A + beta |M_t| R/J of the undamaged
   springs divided by their stiffnesses (m): with delta_0 where the strength check first held,
   t/t_0 = g((delta - delta_0) / w_c) along the envelope, D = 1 - (delta_0 / delta) g, unloading towards the
   origin (D is kept: no healing), the bond breaks at delta = delta_0 + w_c. softening is the energy per unit
   bond area (J/m^2) that the softening branch dissipates in pure tension, G_b; the critical opening is
   w_c = k G_b / (f sigma_t) (f the bond's strength factor) with k and g of the law: 1 linear (k 2, g = 1 - x),
   2 bilinear (k 5, fib Model Code 2010's shape: g = 1 - 4x to 0.2 at x = 0.2, then 0.25 (1 - x)),
   3 exponential (k = ln(100)/0.99, g = 100^-x: the bond breaks at 1 % of its strength, the rest released).
   The energy dissipated, sum of psi_0 dD (psi_0 the undamaged springs' energy), is tallied as softening.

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
  // UMAX: largest opening (Hentz), plastic elongation (steel), largest effective separation (cohesive);
  // DMG: damage, DELTA0: effective separation (m) at the onset of softening, 0 before it (cohesive)
  enum Slot { R0 = 0, FS = 1, MB = 4, MT = 7, UMAX = 8, GN = 9, XREF = 10, DMG = 13, DELTA0 = 14, NHIST = 15 };
  enum Model { PARALLEL = 1, HENTZ = 2, STEEL = 3, COHESIVE = 4 };
  enum Law { NO_LAW = 0, LINEAR = 1, BILINEAR = 2, EXPONENTIAL = 3 };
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
  int *law;                  // the cohesive model's softening law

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
  // keep: the share (1 - D) of the stored shear force and moments the bond transmits (1 but for cohesive)
  struct BondResponse {
    double tn, energy = 0.0;
    int mode;
    double fs_mag = 0.0, mb_mag = 0.0, mt_mag = 0.0;
    double keep = 1.0;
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
  static constexpr int PREFETCH_AHEAD = 8;    // bond list entries
  void prefetch(int n) const;
  void remove_bond(int i, tagint partner);

  // shared geometry, kinematics and bookkeeping
  void bond_state(int n, int a, int b, bool cached, double *&ha, double *&hb) const;
  void section(int type, double ra, double rb, double r0, BondGeometry &g) const;
  void bond_geometry(int a, int b, int type, double *s, BondGeometry &g) const;
  void increment(const BondGeometry &g, double *s) const;
  void apply_forces(const BondGeometry &g, const double *s, const BondResponse &r);
  void break_bond(int n, const BondGeometry &g, const double *s, const BondResponse &r);

  // the four force laws with their strength checks, and their elastic parts
  double strength(int type, tagint ti, tagint tj) const;
  double elastic_energy(const BondGeometry &g, double tn, double fs2, double mb2, double mt2) const;
  BondResponse parallel_law(const BondGeometry &g, const double *s) const;
  HentzLimits hentz_limits(const BondGeometry &g, double sf) const;
  double hentz_force(const BondGeometry &g, double umax, const HentzLimits &hz) const;
  double hentz_energy(const BondGeometry &g, double tn, double fs2) const;
  BondResponse hentz_law(const BondGeometry &g, const double *s, double umax_old);
  double steel_axial(const BondGeometry &g, const double *s, double &du) const;
  BondResponse steel_law(const BondGeometry &g, double *s);
  double critical_opening(int type, double sf) const;
  BondResponse cohesive_state(const BondGeometry &g, const double *s, bool detail) const;
  BondResponse cohesive_law(const BondGeometry &g, double *s);
};

}    // namespace LAMMPS_NS

#endif
