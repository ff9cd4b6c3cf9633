/* Run-time registration of the TBBM fix styles in Debian's unmodified libliggghts.

   LIGGGHTS has no plugin registry: Modify keeps its style table in the private member
   `fix_map`, filled at construction from the compiled style list. We reach that member with the
   standard explicit-instantiation access idiom (an explicit instantiation may name a private
   member; a friend function defined in it hands the pointer-to-member out), and add our styles.

   `clear` destroys and rebuilds Modify (LAMMPS::destroy + LAMMPS::create), which would forget
   the styles. libliggghts calls LAMMPS::create() through its PLT, so a definition here (in the
   launcher executable, exported with -rdynamic, or in the LD_PRELOAD library) interposes it:
   it calls the library's own create() found with dlsym(RTLD_NEXT) and then registers again.
   The LAMMPS constructor itself calls create(), so the styles exist from the first command. */

#include <dlfcn.h>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "comm.h"
#include "fix_bond_timoshenko.h"
#include "fix_tbbm_contacts.h"
#include "fix_tbbm_leapfrog.h"
#include "fix_tbbm_load.h"
#include "fix_tbbm_plane.h"
#include "lammps.h"
#include "modify.h"
#include "universe.h"

namespace {

using LAMMPS_NS::Fix;
using LAMMPS_NS::LAMMPS;
typedef Fix *(*FixCreator)(LAMMPS *, int, char **);
typedef std::map<std::string, FixCreator> FixMap;

template <typename Tag, typename Tag::type Member>
struct Expose {
  friend typename Tag::type member_of(Tag) { return Member; }
};
struct ModifyFixMap {
  typedef FixMap *LAMMPS_NS::Modify::*type;
  friend type member_of(ModifyFixMap);
};
template struct Expose<ModifyFixMap, &LAMMPS_NS::Modify::fix_map>;

template <class T>
Fix *make_fix(LAMMPS *lmp, int narg, char **arg) {
  return new T(lmp, narg, arg);
}

}  // namespace

extern "C" void tbbm_liggghts_register(LAMMPS *lmp) {
  if (!lmp || !lmp->modify) return;
  FixMap *styles = lmp->modify->*member_of(ModifyFixMap());
  if (!styles) return;
  (*styles)["bond/timoshenko"] = &make_fix<LAMMPS_NS::FixBondTimoshenko>;
  (*styles)["tbbm/leapfrog"] = &make_fix<LAMMPS_NS::FixTbbmLeapfrog>;
  (*styles)["tbbm/contacts"] = &make_fix<LAMMPS_NS::FixTbbmContacts>;
  (*styles)["tbbm/plane"] = &make_fix<LAMMPS_NS::FixTbbmPlane>;
  (*styles)["tbbm/load"] = &make_fix<LAMMPS_NS::FixTbbmLoad>;
  static bool told = false;
  if (!told && getenv("TBBM_LIGGGHTS_QUIET") == NULL) {
    int rank = 0;
    MPI_Comm_rank(lmp->world, &rank);
    if (rank == 0 && lmp->screen) fprintf(lmp->screen, "TBBM: fix styles bond/timoshenko, tbbm/leapfrog, tbbm/contacts, tbbm/plane and tbbm/load registered\n");
    told = true;
  }
}

// interposes libliggghts' LAMMPS::create(): re-registers after every construction and `clear`
void LAMMPS_NS::LAMMPS::create() {
  typedef void (*CreateFn)(LAMMPS_NS::LAMMPS *);
  static CreateFn real = reinterpret_cast<CreateFn>(dlsym(RTLD_NEXT, "_ZN9LAMMPS_NS6LAMMPS6createEv"));
  if (!real) {
    fprintf(stderr, "TBBM: cannot find libliggghts' LAMMPS::create (%s)\n", dlerror());
    abort();
  }
  real(this);
  tbbm_liggghts_register(this);
}
