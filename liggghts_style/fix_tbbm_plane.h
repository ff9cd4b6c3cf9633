/* fix tbbm/plane: a planar platen for LIGGGHTS 3.8 that moves at constant velocity, or driven by a
   force along its normal, and touches particles with the core's particle-platen law
   (tbbm::PlaneContact: Hertz on a plane, incremental tangential force, the law of the YADE uniaxial
   script's platens); it may carry a group of atoms along its normal. This class only translates:
   atom state in, the core's loads out, the plane's position and the force on it as output.
   See doc/fix_tbbm_plane.md. Registered at run time by the launcher or the LD_PRELOAD library. */

#ifndef TBBM_FIX_TBBM_PLANE_H
#define TBBM_FIX_TBBM_PLANE_H

#include <cstdio>
#include <string>
#include <vector>

#include "fix.h"
#include "tbbm/harness.hpp"
#include "tbbm/plane_contact.hpp"

namespace LAMMPS_NS {

class FixTbbmPlane : public Fix {
 public:
  FixTbbmPlane(class LAMMPS *, int, char **);
  ~FixTbbmPlane();
  int setmask();
  void init();
  void setup(int);
  void post_force(int);
  void post_run();
  void end_of_step();
  double compute_vector(int);
  int modify_param(int, char **);

  // for fix tbbm/leapfrog (energies and the unbalanced-force scale of the project's time series),
  // this rank, the last stepping evaluation:
  // the force scale: |load| on each touching particle
  tbbm::UnbalancedForce step_scale() const;
  // called after the particles have been moved (v, omega at n + 1/2): the wall's work on its
  // path (at the velocity it moved with in this step), the energy particles and wall put into the contacts (at the mid-step
  // velocities), the elastic energy the contacts store now (J); work_ahead, into_ahead: the parts of
  // work and into after the instant of the step's forces (the same on v(n+1/2), times 1/2)
  void step_energy(double &work, double &into, double &stored, double &work_ahead, double &into_ahead);

  void grow_arrays(int);
  void copy_arrays(int, int, int);
  void set_arrays(int);
  int pack_exchange(int, double *);
  int unpack_exchange(int, double *);
  int pack_restart(int, double *);
  void unpack_restart(int, int);
  int size_restart(int);
  int maxsize_restart();
  void write_restart(FILE *);
  void restart(char *);
  double memory_usage();

  static const int NS = tbbm::PlaneContact::kPropertySize;  // per-atom contact state

  double hook_seconds() const { return hook_seconds_; }  // s, this rank, in the per-step hook

 private:
  double hook_seconds_ = 0.0;
  tbbm::PlaneContact law_;
  tbbm::PlaneMaterial material_;
  double point_[3];      // m, the plane's position for the next force evaluation
  double normal_[3];     // -, unit, towards the particles
  double velocity_[3];   // m/s, the velocity of the last move (evaluations use it, then a drive updates it)
  double prescribed_[3]; // m/s, the velocity keyword: always, or after force_until when driven
  // force-driven (keyword force): a rigid body of mass_ free along normal_, pushed by force_ and the particles
  bool driven_;
  double force_, mass_, force_until_;  // N, kg, s
  double force_ramp_;    // s, the force grows from 0 to force_ over this time (0: at once)
  double alpha_, damping_until_;       // the damping of the plane's resultant, until that time (s)
  double speed_;         // m/s along normal_, of the driven motion (0 at the start)
  // carried atoms (keyword carry): their velocity component along the axis of normal_ is the plane's
  std::string carry_id_;
  int carrybit_;
  int axis_;             // the coordinate axis of normal_ (carry needs one), -1 when oblique
  double **state_;       // per atom: the core's contact properties (elastic tangential force)
  double local_[5];      // this rank, last evaluation: force on the plane (3), contacts, list rebuilds
  double total_[5];      // summed over the ranks (when total_step_ == eval_step_)
  double eval_point_[3]; // m, where the plane was at the last evaluation
  long long eval_step_, total_step_;
  // the loads of the last stepping evaluation on each touching local atom, with the velocities
  // they were computed from (for step_energy)
  struct Touch { int i; double load[6], v[6]; };
  std::vector<Touch> touch_;
  double stored_;        // this rank, last stepping evaluation: elastic energy in the contacts (J)
  double estar_, shear_coef_;  // the core's E* and 4 G/(2 - nu), for the stored energy
  // rows file: step, force on the plane (3), contacts, point after the step (3)
  std::string file_;
  int every_;
  FILE *fp_;
  long long row_step_;   // step of the last row written
  int restarted_;        // continued from a restart file: the rows file is appended to
  // the candidate list: the local atoms that may touch the plane before the next rebuild
  // (increasing index); see fix_tbbm_plane.cpp for the criterion
  double skin_arg_;      // m, the skin keyword: < 0 automatic, 0 no list
  double skin_;          // m, the skin in use (0: every local atom every step)
  double margin_;        // m, round-off allowance of the criterion
  std::vector<int> list_;
  std::vector<double> ref_x_;  // m, 3 per local atom: positions at the rebuild (when measured)
  double ref_point_[3];  // m, the plane's point at the rebuild
  bool listed_;          // list_ is valid for the current atom indices
  bool at_build_;        // the list was made at a neighbor-list build (positions = the neighbor's)
  bool measured_;        // the displacement is measured each step (ref_x_), not bounded by the neighbor's check
  bigint ncalls_;        // neighbor->ncalls when the list was made
  int nlocal_;           // atom->nlocal when the list was made
  long long rebuilds_;   // this rank's list rebuilds
  bool neighbor_bounds_displacement() const;
  void build_list();
  bool list_valid();
  void write_row();
  void evaluate(bool stepping);
  void drive();
  void carry();
  void parse(int, char **);
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
