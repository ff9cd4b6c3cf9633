/* fix tbbm/plane: a planar platen for LIGGGHTS 3.8 that moves at constant velocity and touches
   particles with the core's particle-platen law (tbbm::PlaneContact: Hertz on a plane, incremental
   tangential force, the law of the YADE uniaxial script's platens). This class only translates:
   atom state in, the core's loads out, the plane's position and the force on it as output.
   See doc/fix_tbbm_plane.md. Registered at run time by the launcher or the LD_PRELOAD library. */

#ifndef TBBM_FIX_TBBM_PLANE_H
#define TBBM_FIX_TBBM_PLANE_H

#include <string>

#include "fix.h"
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
  double compute_vector(int);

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

 private:
  tbbm::PlaneContact law_;
  tbbm::PlaneMaterial material_;
  double point_[3];      // m, the plane's position for the next force evaluation
  double normal_[3];     // -, unit, towards the particles
  double velocity_[3];   // m/s
  double **state_;       // per atom: the core's contact properties (elastic tangential force)
  double local_[4];      // this rank, last evaluation: force on the plane (3), contacts
  double total_[4];      // summed over the ranks (when total_step_ == eval_step_)
  double eval_point_[3]; // m, where the plane was at the last evaluation
  long long eval_step_, total_step_;
  void evaluate(bool stepping);
  void parse(int, char **);
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
