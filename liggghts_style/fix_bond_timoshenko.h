/* fix bond/timoshenko: Timoshenko beam bonds (Brown, Chen & Ooi 2014) for LIGGGHTS 3.8.

   The physics is the project's host-independent core (core/, tbbm::TimoshenkoBeamBond); this
   class is the LIGGGHTS plumbing: argument parsing, bond creation, per-atom bond tables that
   follow atoms through exchange and restart, force application, breakage bookkeeping, output.
   See doc/fix_bond_timoshenko.md. The style is registered at run time by the launcher
   (liggghts-tbbm) or the LD_PRELOAD library (libtbbm_liggghts_preload.so). */

#ifndef TBBM_FIX_BOND_TIMOSHENKO_H
#define TBBM_FIX_BOND_TIMOSHENKO_H

#include <string>
#include <vector>

#include "fix.h"
#include "tbbm/timoshenko_bond.hpp"

namespace LAMMPS_NS {

class FixBondTimoshenko : public Fix {
 public:
  FixBondTimoshenko(class LAMMPS *, int, char **);
  ~FixBondTimoshenko();
  int setmask();
  void init();
  void setup(int);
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
  void step_scale(double &sum, int &count) const;  // sum |end force| and count of acting bonds (this rank, smaller-tag side)
  double released_energy() const { return released_; }  // J, this rank: strain energy of bonds broken this step
  bool created() const { return created_ != 0; }
  void write_bond_file(const char *path);

  // per-bond record in an atom's table: partner tag, core properties, failure time, failure position
  static const int REC = 1 + tbbm::TimoshenkoBeamBond::kPropertySize + 1 + 3;

 private:
  tbbm::TimoshenkoBeamBond bond_;
  tbbm::BondParameters params_;
  std::string pairs_file_, bond_file_;
  int maxb_;                 // bond slots per atom
  int width_;                // 1 + maxb_ * REC
  double **tab_;             // per-atom: [0] count, then records
  int created_;
  double longest_;           // longest bond created (m), for the ghost cutoff
  double released_;          // this rank, this step
  int every_;                // bond_file every N steps (0: only at fix_modify write)
  int nvec_;
  double vec_[12];

  void parse(int, char **);
  void create_bonds();
  void add_record(int i, int partner_tag, const double *props);
  void apply_stored(int i);
  void tally(double *out);   // counts and energies of the bonds on this rank (smaller-tag side)
  void refresh_local();
  int nlocal_rows_;
  int maxlocal_;
  long id_offset_;           // added to tags for the core's ids (strength draws); -1: 0-based indices
  double scale_sum_;
  int scale_count_;
  [[noreturn]] void illegal(const std::string &what);
};

}  // namespace LAMMPS_NS

#endif
