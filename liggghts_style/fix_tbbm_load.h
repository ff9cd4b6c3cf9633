/* fix tbbm/load: a load on a structure of bonded spheres (docs/structures.md), scaled by the ramp
   factor min(1, t / ramp): dead point forces and moments (fixed directions), a follower line load
   (N/m) on a chain or ring, a follower pressure (Pa) on a triangulated surface. The ramp and the
   follower formulas are the TBBM core's (tbbm/structural_loads.hpp), as in the NumPy reference and
   YADE's TbbmStructuralLoad. The fix adds nothing to atom->f itself: fix tbbm/leapfrog asks every
   fix tbbm/load for its share of each atom's external load at the start of its step (positions of
   step n), so the load is damped, does work and scales the unbalanced-force ratio like the particles
   file's loads. Every rank evaluates the whole load from the gathered node positions in the file's
   order, so the result does not depend on the processor split (np 2 = np 1 bit for bit).
   See doc/fix_tbbm_load.md. */

#ifndef TBBM_FIX_TBBM_LOAD_H
#define TBBM_FIX_TBBM_LOAD_H

#include <cstdint>
#include <string>
#include <vector>

#include "fix.h"

namespace LAMMPS_NS {

class FixTbbmLoad : public Fix {
 public:
  FixTbbmLoad(class LAMMPS *, int, char **);
  int setmask() { return 0; }
  double compute_scalar();

  // for fix tbbm/leapfrog (collective): this step's nodal loads from the positions now (step n),
  // at time t (s), the start of the step
  void evaluate(double t);
  // adds this load's force (N) and moment (N m) on local atom i, as evaluated
  void add_to(int i, double force[3], double moment[3]) const;

 private:
  std::string kind_, file_;
  double intensity_, ramp_, axis_[3];
  std::vector<int> tags_;                 // the load's nodes (atom IDs), in the file's order of first use
  std::vector<std::int32_t> node_of_tag_;  // tag -> node index, -1 if not a node
  std::vector<std::int32_t> items_;       // line: 2 node indices per segment; pressure: 3 per triangle
  std::vector<double> dead_;              // dead: 6 per node (force, moment at full load)
  std::vector<double> x_, f_, m_;         // per node, 3: gathered positions, this step's force and moment
  double scale_;                          // ramp factor of the evaluated step

  void read_file();
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
