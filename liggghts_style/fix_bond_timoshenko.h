/* fix bond/timoshenko: Timoshenko beam bonds (Brown, Chen & Ooi 2014) for LIGGGHTS 3.8.

   The physics is the project's host-independent core (core/, tbbm::TimoshenkoBeamBond); this
   class is the LIGGGHTS plumbing: argument parsing, bond creation, per-atom bond tables that
   follow atoms through exchange and restart, force application, breakage bookkeeping, output.
   See doc/fix_bond_timoshenko.md. The style is registered at run time by the launcher
   (liggghts-tbbm) or the LD_PRELOAD library (libtbbm_liggghts_preload.so). */

#ifndef TBBM_FIX_BOND_TIMOSHENKO_H
#define TBBM_FIX_BOND_TIMOSHENKO_H

#include <cstdint>
#include <string>
#include <vector>

#include "fix.h"
#include "tbbm/harness.hpp"
#include "tbbm/timoshenko_bond.hpp"

namespace LAMMPS_NS {

class FixBondTimoshenko : public Fix {
 public:
  FixBondTimoshenko(class LAMMPS *, int, char **);
  ~FixBondTimoshenko();
  int setmask();
  void init();
  void setup(int);
  void setup_pre_exchange();
  void pre_exchange();
  void pre_neighbor();
  void post_force(int);
  void end_of_step();
  void post_run();

  double compute_scalar();
  double compute_vector(int);
  int modify_param(int, char **);
  double extend_cut_ghost();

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

  // for fix tbbm/leapfrog (same-step bookkeeping, all collective)
  double energy_total();               // J, intact bonds, each bond once
  int broken_total();                  // broken bonds so far, each bond once
  // the force scale of the unbalanced-force ratio: |end force| of the acting bonds (this rank, smaller-tag side), this step
  tbbm::UnbalancedForce step_scale() const;
  // the moment scale of the structures' unbalanced-load ratio: |end-a moment| of the intact bonds (this rank,
  // smaller-tag side), after this step (N m)
  double step_moment_scale() const;
  double released_energy() const { return released_; }  // J, this rank: strain energy of bonds broken this step
  bool created() const { return created_ != 0; }
  void write_bond_file(const char *path);

  // for fix tbbm/contacts: the slot of local atom i's bond with the atom of tag `partner`, -1 if
  // none; whether it is intact now; its overlap at bonding (m, where a later contact starts)
  int bond_slot(int i, int partner) const;
  bool bond_intact(int i, int slot) const {
    // a bit per slot while the list holds (the tables' records are kilobytes apart: one cache miss per
    // pair and step), else the record itself (written at once on failure)
    if (list_valid_ && i < list_nlocal_) return (intact_bits_[static_cast<size_t>(i)] >> slot) & 1u;
    return record(i, slot)[1 + tbbm::TimoshenkoBeamBond::kFailure] == 0.0;
  }
  double bond_overlap0(int i, int slot) const { return record(i, slot)[1 + tbbm::TimoshenkoBeamBond::kOverlap0]; }

  // per-bond record in an atom's table: partner tag, core properties, failure time, failure position
  static const int REC = 1 + tbbm::TimoshenkoBeamBond::kPropertySize + 1 + 3;

  double hook_seconds() const { return hook_seconds_; }  // s, this rank, in the per-step hook

 private:
  double hook_seconds_ = 0.0;
  tbbm::TimoshenkoBeamBond bond_;
  tbbm::BondParameters params_;
  std::string pairs_file_, bond_file_, sections_file_;
  // bond sections: [0] the fix's own keywords, [k] line k of the sections file (what initialises a
  // bond; the step reads only the frame rule and whether a strength is finite, see bond_)
  std::vector<tbbm::TimoshenkoBeamBond> sections_;
  int maxb_;                 // bond slots per atom
  int width_;                // 1 + maxb_ * REC
  double **tab_;             // per-atom: [0] count, then records
  int created_;
  double longest_;           // longest bond created (m), for the ghost cutoff
  double released_;          // this rank, this step
  int every_;                // bond_file every N steps (0: only at fix_modify write)
  int local_every_;          // local array every N steps (0: none; only for fix_modify write / bond_file)
  int nvec_;
  double vec_[12];

  // The rank's flat bond list (the core's batch interface), rebuilt when atoms migrate or are
  // re-neighboured, authoritative for the bonds in it between rebuilds: the per-atom tables are
  // brought up to date from it (sync_tables) before atoms move and before any output reads them.
  struct Ends { int atom_a, slot_a, atom_b, slot_b; };  // local records of the bond's ends (-1: not on this rank)
  std::vector<std::int32_t> end_a_, end_b_;   // dense body indices (locals: their index; ghosts: nlocal + k)
  std::vector<double> props_;                 // kPropertySize per bond
  std::vector<tbbm::BondLoads> loads_;        // this step's loads
  std::vector<Ends> ends_;
  std::vector<int> ghost_src_;                // atom index of dense body nlocal + k
  std::vector<tbbm::BodyState> bodies_;
  std::vector<int> inc_start_, inc_;          // per local atom, in record order: 2 bond + side (0: end a)
  std::vector<int> slot_bond_;                // scratch of build_list: bond of (atom, slot), -1 none
  std::vector<std::uint64_t> intact_bits_;    // per local atom: bit s set while the bond of slot s is intact
  std::vector<std::size_t> failed_;
  int list_valid_;           // the list matches the current atom indices
  int dirty_;                // the list holds steps the per-atom tables do not have yet
  int list_nlocal_, list_nghost_;
  long version_;             // bumped whenever this rank's bond state or atom order may change
  long tally_version_;       // version_ of tally_loc_
  double tally_loc_[10];

  void parse(int, char **);
  void read_sections();
  void create_bonds();
  void add_record(int i, int partner_tag, const double *props);
  void apply_stored(int i);
  void tally(double *out);   // counts and energies of the bonds on this rank (smaller-tag side)
  void refresh_local();
  void build_list();
  void sync_tables();        // flat list -> per-atom tables (when dirty)
  void invalidate_list();    // atom indices are about to change or have changed
  double *record(int atom, int slot) const { return &tab_[atom][1 + slot * REC]; }
  // current properties of record (atom, slot) of a local atom: the list's copy while it is the
  // state, else the table's
  const double *props_of(int atom, int slot) const {
    if (list_valid_ && dirty_) {
      const int k = slot_bond_[static_cast<size_t>(atom) * maxb_ + slot];
      if (k >= 0) return &props_[static_cast<size_t>(k) * tbbm::TimoshenkoBeamBond::kPropertySize];
    }
    return record(atom, slot) + 1;
  }
  int nlocal_rows_;
  int maxlocal_;
  long id_offset_;           // added to tags for the core's ids (strength draws); -1: 0-based indices
  // per-atom array (dump custom): intact, broken tensile, compressive, shear bonds of each owned atom,
  // from its own table (each bond sits in both atoms' tables, so no ghost sums are needed)
  static const int NPERATOM = 4;
  double **peratom_;
  int peratom_valid_;        // 0: a bond broke or atoms moved since the last refresh_peratom
  void refresh_peratom();
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
