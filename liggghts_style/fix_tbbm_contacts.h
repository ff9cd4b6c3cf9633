/* fix tbbm/contacts: particle-particle contacts for LIGGGHTS 3.8 with the core's Hertz-Mindlin
   no-slip law and rolling resistance (tbbm::HertzMindlinContact), the contacts the YADE plugin
   and the reference engine compute: pairs with an intact bond of a fix bond/timoshenko get no
   contact, a broken bond's contact is measured from the bond's overlap at bonding, and it starts
   in the step after the failure. This class only translates: candidate pairs, the per-atom
   contact history, atom state in, the core's loads out. Use it with `pair_style none`.
   See doc/fix_tbbm_contacts.md. Registered at run time by the launcher or the LD_PRELOAD library. */

#ifndef TBBM_FIX_TBBM_CONTACTS_H
#define TBBM_FIX_TBBM_CONTACTS_H

#include <string>
#include <vector>

#include "fix.h"
#include "tbbm/harness.hpp"
#include "tbbm/hertz_mindlin.hpp"

namespace LAMMPS_NS {

class FixBondTimoshenko;

class FixTbbmContacts : public Fix {
 public:
  FixTbbmContacts(class LAMMPS *, int, char **);
  ~FixTbbmContacts();
  int setmask();
  void init();
  void setup_pre_force(int);
  void pre_force(int);
  void setup_pre_exchange();
  void pre_exchange();
  void setup_pre_neighbor();
  void pre_neighbor();
  void post_run();
  double compute_vector(int);
  double extend_cut_ghost();

  // for fix tbbm/leapfrog (energies and the unbalanced-force scale of the project's time series),
  // this rank, the last stepping evaluation, each contact once over all ranks:
  // the force scale: |force on j| of each contact
  tbbm::UnbalancedForce step_scale() const { return scale_; }
  // the energy the particles gave the contacts in that step (J; -power of the contact loads at the
  // velocities they were computed from, x dt) and the elastic energy the contacts store now (J)
  void step_energy(double &work, double &stored) const;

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

  static const int NP = tbbm::HertzMindlinContact::kPropertySize;  // the core's per-contact properties
  static const int REC = 1 + NP;                                    // record: partner tag, properties

  double hook_seconds() const { return hook_seconds_; }  // s, this rank, in the per-step hook
  // N, local atom i: the force of its particle contacts in the last evaluation (the per-atom array)
  const double *contact_force(int i) const { return cf_[i]; }

 private:
  double hook_seconds_ = 0.0;
  tbbm::HertzMindlinContact law_;
  tbbm::ContactMaterial material_;
  // type_material: [type] its own material (has_type_material_[type] 1), others the fix's own; with any,
  // a core model per pair of types, laws_[ti * (ntypes + 1) + tj] (ti the first atom's type)
  std::vector<tbbm::ContactMaterial> type_material_;
  std::vector<char> has_type_material_;
  std::vector<tbbm::HertzMindlinContact> laws_;
  const tbbm::HertzMindlinContact &law_of(int ti, int tj) const {
    return laws_.empty() ? law_ : laws_[static_cast<size_t>(ti) * (type_material_.size()) + static_cast<size_t>(tj)];
  }
  std::string bonds_id_;
  std::vector<char> member_type_;  // [type] 1: a structural member (no contacts between two of its atoms)
  FixBondTimoshenko *bonds_;
  int maxc_;           // contact records per atom
  int width_;          // 1 + maxc_ * REC
  double **tab_;       // per atom: [0] count, then records sorted by partner tag
  double **cf_;        // per atom: the contacts' force in the last evaluation (N), rebuilt every step
  int local_every_;    // local array every N steps (0: none)
  double rmax_;        // largest radius (all ranks), for the ghost cutoff

  // candidate pairs (i local; j local with j > i, or ghost), rebuilt when atom indices change
  struct Candidate { int i, j, bond_slot; };
  std::vector<Candidate> cand_;
  int valid_;
  // one evaluation's results, per candidate
  struct Result {
    int in_contact, kind, sliding;
    double props[NP];
    double load_i[6], load_j[6];  // force(3) torque(3) on i and j
    double overlap, normal_force;
  };
  std::vector<Result> res_;
  struct Share { int partner, k, side; };  // a contact's load on one local atom
  std::vector<int> share_start_;
  std::vector<Share> share_;
  tbbm::UnbalancedForce scale_;  // this rank, last stepping evaluation (see step_scale, step_energy)
  double work_, stored_;
  double counts_[4];   // this rank, last evaluation: contacts, of broken bonds, skipped intact overlapping, sliding
  double totals_[4];
  long long eval_step_, total_step_;
  int nrows_, maxrows_;

  void parse(int, char **);
  void build_candidates();
  void evaluate(bool stepping);
  double *find(int a, int partner) const;        // record of partner in atom a's table, or NULL
  void store(int a, int partner, const double *props);
  void erase(int a, int partner);
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
