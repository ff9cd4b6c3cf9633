/* fix tbbm/leapfrog: the reference engine's particle update (docs/bond-algorithm.md section 4)
   for LIGGGHTS, so that a TBBM run in LIGGGHTS integrates exactly as the NumPy reference and
   YADE do (leap-frog: forces from x_n and v_{n-1/2}, then v, then x), instead of LIGGGHTS's
   velocity Verlet (fix nve/sphere). Also: YADE-style non-viscous damping until damping_until,
   blocked degrees of freedom (blocked components keep their velocity), constant external
   force/moment until load_until, per-particle mass and moment of inertia, the orientation
   quaternion, the project's time series and unbalanced-force stop criterion.
   See doc/fix_tbbm_leapfrog.md. */

#ifndef TBBM_FIX_TBBM_LEAPFROG_H
#define TBBM_FIX_TBBM_LEAPFROG_H

#include <cstdio>
#include <string>
#include <vector>

#include "fix.h"
#include "tbbm/harness.hpp"

namespace LAMMPS_NS {

class FixBondTimoshenko;
class FixTbbmPlane;
class FixTbbmContacts;
class FixTbbmLoad;

class FixTbbmLeapfrog : public Fix {
 public:
  FixTbbmLeapfrog(class LAMMPS *, int, char **);
  ~FixTbbmLeapfrog();
  int setmask();
  void init();
  void setup(int);
  void final_integrate();
  void post_run();
  double compute_vector(int);
  int modify_param(int, char **);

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

  // per-atom record: quat(4) mass inertia blocked ext_force(3) ext_moment(3) load_until force(3) moment(3)
  enum { Q = 0, MASS = 4, INERTIA = 5, BLOCKED = 6, FEXT = 7, MEXT = 10, LOAD_UNTIL = 13, FORCE = 14, MOMENT = 17,
         PA = 20 };

  double hook_seconds() const { return hook_seconds_; }  // s, this rank, in the per-step hook

 private:
  double hook_seconds_ = 0.0;
  double alpha_, damping_until_, gravity_[3], tolerance_;
  int every_;
  int stop_every_;               // steps at which a deck may end the run and ask for a row (fix_modify row)
  long long steps_;              // total steps of the scene (a row is written at the last one)
  std::string particles_file_, timeseries_file_, bonds_id_;
  std::vector<int> track_;
  FixBondTimoshenko *bonds_;
  std::vector<FixTbbmPlane *> planes_;      // every fix tbbm/plane: their energies and force scale
  std::vector<FixTbbmContacts *> contacts_;  // every fix tbbm/contacts: likewise
  std::vector<FixTbbmLoad *> loads_;        // every fix tbbm/load: external loads added to the particles file's
  double moment_length_;         // m, > 0: the structures' unbalanced-load ratio (moments over this length)
  double **pa_;
  int started_, restarted_, halted_;
  tbbm::EnergyBalance balance_;  // external work and measured dissipation, accumulated (all ranks)
  double unbalanced_;
  double contact_energy_;        // J, stored in the particle contacts after the last step (all ranks)
  double plane_stored_;          // J, stored in the plane contacts after the last step (all ranks)
  // the last step's work and dissipation after the instant of its forces, and its kinetic energy at the
  // whole-step velocities (all ranks): the rows' energy columns are at that instant
  double work_ahead_, dissipated_ahead_, kinetic_;
  long long unbalanced_step_;    // step of unbalanced_
  long long row_step_;           // step of the last time-series row
  double dt0_;                   // timestep of the first run
  FILE *ts_;

  void parse(int, char **);
  void read_particles();
  void row(bool first);
  void write_state(const char *path);
  void write_timing(const char *path);
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
