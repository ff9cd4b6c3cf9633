/* fix bond/timoshenko: see fix_bond_timoshenko.h and doc/fix_bond_timoshenko.md.

   Where the bond state lives: every bond is stored twice, once in the per-atom table of each of
   its two atoms (record: partner tag, the core's properties, failure time, failure position);
   the tables travel with the atoms (exchange, restart). The rank that owns an atom computes all
   of that atom's bonds, with the partner as a local or ghost atom, and applies only its own
   atoms' forces and torques: a bond between two local atoms once (both ends applied), a bond to
   a ghost once on each of the two ranks (each applies its own end). The core computes a bond in
   canonical order (smaller tag first) from identical inputs on both ranks (ghost x, v, omega
   are exact copies with `communicate single vel yes`), so the copies stay bit-identical: no
   reverse communication, no dependence on newton or on the processor split. Output counts each
   bond once, from its smaller-tag atom.

   Per step, the bonds a rank computes form one flat list for the core's batch kernel
   (TimoshenkoBeamBond::calculateForces): body states gathered by dense index, end a = the
   smaller tag, the list's own contiguous property blocks. The list is built from the tables
   when atom indices change (setup, re-neighbouring: pre_exchange / pre_neighbor, any exchange
   or copy callback) and is the authoritative state of its bonds in between: sync_tables()
   writes it back to the tables before atoms move (and for restart files), output reads the
   list's copy (props_of). A bond that breaks is written back at once, with its failure time and
   position. Each atom's loads are summed in the order of its table records, as before. */

#include "fix_bond_timoshenko.h"
#include "tbbm_rows.h"
#include "tbbm_timer.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;
using tbbm::TimoshenkoBeamBond;

namespace {

const int NLOCALCOLS = 28;   // i j intact failure failure_time fpos(3) F(12) stress(3) strength(3) energy length0
const char *MODE[] = {"none", "tensile", "compressive", "shear"};

// keyword of this fix for a key of the core's ParameterError
std::string keyword_of(const std::string &key) {
  std::string k = key.compare(0, 5, "bond.") == 0 ? key.substr(5) : key;
  if (k.compare(0, 4, "cov_") == 0) return "cov";
  if (k == "frame_rule") return "frame";
  return k;
}

inline tbbm::Vec3 v3(const double *p) { return tbbm::Vec3{p[0], p[1], p[2]}; }

}  // namespace

/* ---------------------------------------------------------------------- */

FixBondTimoshenko::FixBondTimoshenko(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), maxb_(16), width_(0), tab_(NULL), created_(0), longest_(0.0),
      released_(0.0), every_(0), local_every_(1), nvec_(10), list_valid_(0), dirty_(0), list_nlocal_(-1),
      list_nghost_(-1), version_(0), tally_version_(-1), nlocal_rows_(0), maxlocal_(0), id_offset_(0),
      peratom_(NULL), peratom_valid_(0) {
  for (int k = 0; k < 12; k++) vec_[k] = 0.0;
  for (int k = 0; k < 10; k++) tally_loc_[k] = 0.0;
  params_.young = NAN;
  params_.poisson = NAN;
  parse(narg, arg);
  try {
    bond_.setup(params_);
  } catch (const tbbm::ParameterError &e) {
    illegal(keyword_of(e.key()) + " " + e.value() + " (" + e.what() + ")");
  }
  sections_.assign(1, bond_);
  if (!sections_file_.empty()) read_sections();

  restart_global = 1;
  restart_peratom = 1;
  scalar_flag = 1;
  extscalar = 1;
  vector_flag = 1;
  size_vector = nvec_;
  extvector = 1;
  global_freq = 1;
  local_flag = local_every_ > 0 ? 1 : 0;
  size_local_rows = 0;
  size_local_cols = NLOCALCOLS;
  local_freq = local_every_ > 0 ? local_every_ : 1;
  array_local = NULL;
  nevery = 1;
  peratom_flag = 1;
  size_peratom_cols = NPERATOM;
  peratom_freq = 1;  // kept current at the end of every step (recounted only when a bond broke or atoms moved)

  width_ = 1 + maxb_ * REC;
  comm->maxexchange_fix += width_;
  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
  for (int i = 0; i < atom->nlocal; i++) tab_[i][0] = 0.0;
}

FixBondTimoshenko::~FixBondTimoshenko() {
  atom->delete_callback(id, 0);
  atom->delete_callback(id, 1);
  memory->destroy(tab_);
  memory->destroy(array_local);
  memory->destroy(peratom_);
  bond_.stopping();
}

int FixBondTimoshenko::setmask() {
  int mask = 0;
  mask |= PRE_EXCHANGE;
  mask |= PRE_NEIGHBOR;
  mask |= POST_FORCE;
  mask |= END_OF_STEP;
  return mask;
}

/* ---------------------------------------------------------------------- */

void FixBondTimoshenko::illegal(const std::string &what) {
  std::string msg = "Illegal fix bond/timoshenko command: " + what;
  error->all(FLERR, msg.c_str());
  throw std::runtime_error(msg);  // not reached: error->all exits
}

namespace {
bool parse_double(const char *s, bool allow_inf, double &out) {
  if (allow_inf && (strcmp(s, "inf") == 0 || strcmp(s, "INF") == 0 || strcmp(s, "infinity") == 0)) {
    out = INFINITY;
    return true;
  }
  char *end = NULL;
  errno = 0;
  out = strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE) return false;
  if (!std::isfinite(out)) return false;
  return true;
}
bool parse_int(const char *s, long long &out) {
  char *end = NULL;
  errno = 0;
  out = strtoll(s, &end, 10);
  return !(end == s || *end != '\0' || errno == ERANGE);
}
// One keyword of the parameters a bond section may set (young ... strength_limit), at arg[0] with
// `avail` values after it, applied to p: returns the values it consumed, 0 when arg[0] is not such a
// keyword, -1 with `why` set when a value is bad (the keyword and value named).
int section_keyword(tbbm::BondParameters &p, int avail, char **arg, std::string &why) {
  const std::string k(arg[0]);
  const bool finite = k == "young" || k == "poisson" || k == "shear_form_factor" || k == "radius" ||
                      k == "radius_multiplier";
  const bool strength = k == "tensile_strength" || k == "compressive_strength" || k == "shear_strength";
  const int n = finite || strength || k == "strength_limit" ? 1 : k == "cov" ? 3 : 0;
  if (n == 0) return 0;
  if (avail < n) {
    why = k + " needs " + std::to_string(n) + " value" + (n > 1 ? "s" : "");
    return -1;
  }
  if (k == "strength_limit") {
    const std::string v(arg[1]);
    if (v == "clip") p.strength_limit = tbbm::StrengthLimit::Clip;
    else if (v == "truncate") p.strength_limit = tbbm::StrengthLimit::Truncate;
    else { why = "strength_limit " + v + " must be clip or truncate"; return -1; }
    return 1;
  }
  double v[3];
  for (int c = 0; c < n; c++)
    if (!parse_double(arg[1 + c], strength, v[c])) {
      why = k + " " + arg[1 + c] + " is not a" + (strength ? " number or inf" : " finite number");
      return -1;
    }
  if (k == "young") p.young = v[0];
  else if (k == "poisson") p.poisson = v[0];
  else if (k == "shear_form_factor") p.shear_form_factor = v[0];
  else if (k == "radius") p.radius = v[0];
  else if (k == "radius_multiplier") p.radius_multiplier = v[0];
  else if (k == "tensile_strength") p.tensile_strength = v[0];
  else if (k == "compressive_strength") p.compressive_strength = v[0];
  else if (k == "shear_strength") p.shear_strength = v[0];
  else {
    p.cov_compressive = v[0];
    p.cov_tensile = v[1];
    p.cov_shear = v[2];
  }
  return n;
}
}  // namespace


void FixBondTimoshenko::parse(int narg, char **arg) {
  bool have_young = false, have_poisson = false;
  int iarg = 3;
  auto need = [&](int n) {
    if (iarg + n >= narg)
      illegal(std::string(arg[iarg]) + " needs " + std::to_string(n) + " value" + (n > 1 ? "s" : ""));
  };
  auto number = [&](const char *key, const char *text, bool allow_inf) {
    double v;
    if (!parse_double(text, allow_inf, v))
      illegal(std::string(key) + " " + text + " is not a" + (allow_inf ? " number or inf" : " finite number"));
    return v;
  };
  while (iarg < narg) {
    const char *key = arg[iarg];
    std::string k(key);
    std::string why;
    const int used = section_keyword(params_, narg - iarg - 1, &arg[iarg], why);
    if (used < 0) illegal(why);
    if (used > 0) {
      if (k == "young") have_young = true;
      if (k == "poisson") have_poisson = true;
      iarg += 1 + used;
    } else if (k == "contact_radius_multiplier") {
      need(1);
      params_.contact_radius_multiplier = number(key, arg[iarg + 1], false);
      iarg += 2;
    } else if (k == "seed") {
      need(1);
      char *end = NULL;
      errno = 0;
      unsigned long long s = strtoull(arg[iarg + 1], &end, 10);
      if (end == arg[iarg + 1] || *end != '\0' || errno == ERANGE || arg[iarg + 1][0] == '-')
        illegal(std::string("seed ") + arg[iarg + 1] + " is not a whole number in [0, 2^64)");
      params_.seed = s;
      iarg += 2;
    } else if (k == "frame") {
      need(1);
      std::string v(arg[iarg + 1]);
      if (v == "carried") params_.frame_rule = tbbm::FrameRule::Carried;
      else if (v == "paper") params_.frame_rule = tbbm::FrameRule::Paper;
      else illegal("frame " + v + " must be carried or paper");
      iarg += 2;
    } else if (k == "pairs") {
      need(1);
      pairs_file_ = arg[iarg + 1];
      iarg += 2;
    } else if (k == "sections") {
      need(1);
      sections_file_ = arg[iarg + 1];
      iarg += 2;
    } else if (k == "max_bonds") {
      need(1);
      long long n;
      if (!parse_int(arg[iarg + 1], n) || n < 1 || n > 64)
        illegal(std::string("max_bonds ") + arg[iarg + 1] + " must be a whole number in [1, 64]");
      maxb_ = static_cast<int>(n);
      iarg += 2;
    } else if (k == "id_offset") {
      need(1);
      long long n;
      if (!parse_int(arg[iarg + 1], n) || n < -1 || n > 1000000000)
        illegal(std::string("id_offset ") + arg[iarg + 1] + " must be a whole number >= -1");
      id_offset_ = static_cast<long>(n);
      iarg += 2;
    } else if (k == "bond_file") {
      need(1);
      bond_file_ = arg[iarg + 1];
      iarg += 2;
    } else if (k == "every") {
      need(1);
      long long n;
      if (!parse_int(arg[iarg + 1], n) || n < 0)
        illegal(std::string("every ") + arg[iarg + 1] + " must be a whole number >= 0");
      every_ = static_cast<int>(n);
      iarg += 2;
    } else if (k == "local_every") {
      need(1);
      long long n;
      if (!parse_int(arg[iarg + 1], n) || n < 0 || n > 2000000000)
        illegal(std::string("local_every ") + arg[iarg + 1] + " must be a whole number >= 0");
      local_every_ = static_cast<int>(n);
      iarg += 2;
    } else {
      illegal(std::string("unknown keyword ") + key);
    }
  }
  if (!have_young) illegal("young is required");
  if (!have_poisson) illegal("poisson is required");
}

/* ---------------------------------------------------------------------- */

void FixBondTimoshenko::init() {
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix bond/timoshenko requires atom_style sphere (radius, rmass, omega, torque)");
  if (atom->map_style == 0)
    error->all(FLERR, "Fix bond/timoshenko requires an atom map: use `atom_modify map array` before the box");
  if (comm->ghost_velocity == 0)
    error->all(FLERR, "Fix bond/timoshenko requires ghost velocities: use `communicate single vel yes`");
  if (!created_) {
    create_bonds();
    created_ = 1;
  }
  invalidate_list();
  if (!bond_.isRunning()) bond_.starting();
}

void FixBondTimoshenko::post_run() {
  // between runs the tables are the state (commands may move, delete or write atoms)
  invalidate_list();
  bond_.stopping();
}

double FixBondTimoshenko::extend_cut_ghost() {
  // granular ghosts reach about half of cutghost (host-codes.md): twice the longest bond
  double bound = longest_;
  if (!created_ && pairs_file_.empty()) {
    double rmax = 0.0;
    for (int i = 0; i < atom->nlocal; i++) rmax = std::max(rmax, atom->radius[i]);
    bound = params_.contact_radius_multiplier * 2.0 * rmax;
  }
  return 2.0 * bound;
}

/* ----------------------------------------------------------------------
   sections file: line "K keyword value ...", K = 1, 2, ... in order; each section starts from the
   fix's own parameters and sets what its line names (the keywords of section_keyword).
------------------------------------------------------------------------- */

void FixBondTimoshenko::read_sections() {
  // rank 0 checks each line into its parameters (12 numbers), every rank builds the same models
  int next = 1;
  std::string bad;
  const tbbm::BondParameters base = params_;
  const std::vector<double> rows = tbbm_rows::broadcast(sections_file_, world,
      [&](const std::vector<std::string> &words, std::vector<double> &out) -> std::string {
        long long index;
        if (!parse_int(words[0].c_str(), index) || index != next)
          return "section index " + words[0] + " must be " + std::to_string(next) +
                 " (sections are numbered 1, 2, ... in order; 0 is the fix's own keywords)";
        std::vector<std::string> w(words);
        std::vector<char *> args;
        for (std::string &word : w) args.push_back(&word[0]);
        tbbm::BondParameters p = base;
        for (size_t a = 1; a < args.size();) {
          std::string why;
          const int used = section_keyword(p, static_cast<int>(args.size() - a - 1), &args[a], why);
          if (used < 0) return why;
          if (used == 0)
            return "unknown keyword " + words[a] + " (a section sets young, poisson, shear_form_factor, radius, "
                   "radius_multiplier, tensile_strength, compressive_strength, shear_strength, cov, strength_limit)";
          a += 1 + static_cast<size_t>(used);
        }
        try {
          tbbm::TimoshenkoBeamBond().setup(p);
        } catch (const tbbm::ParameterError &e) {
          return keyword_of(e.key()) + " " + e.value() + " (" + e.what() + ")";
        }
        next++;
        const double v[12] = {p.young, p.poisson, p.shear_form_factor, p.radius, p.radius_multiplier,
                              p.tensile_strength, p.compressive_strength, p.shear_strength, p.cov_compressive,
                              p.cov_tensile, p.cov_shear, p.strength_limit == tbbm::StrengthLimit::Clip ? 1.0 : 0.0};
        out.insert(out.end(), v, v + 12);
        return "";
      }, bad);
  if (!bad.empty()) illegal("sections " + bad);
  for (size_t r = 0; r + 12 <= rows.size(); r += 12) {
    const double *v = &rows[r];
    tbbm::BondParameters p = params_;
    p.young = v[0];
    p.poisson = v[1];
    p.shear_form_factor = v[2];
    p.radius = v[3];
    p.radius_multiplier = v[4];
    p.tensile_strength = v[5];
    p.compressive_strength = v[6];
    p.shear_strength = v[7];
    p.cov_compressive = v[8];
    p.cov_tensile = v[9];
    p.cov_shear = v[10];
    p.strength_limit = v[11] != 0.0 ? tbbm::StrengthLimit::Clip : tbbm::StrengthLimit::Truncate;
    tbbm::TimoshenkoBeamBond model;
    model.setup(p);  // checked on rank 0
    sections_.push_back(model);
    // the step checks breakage when any section has a finite strength (the rule and seed are shared)
    if (model.checksBreakage() && !bond_.checksBreakage()) bond_.setup(p);
  }
}

/* ----------------------------------------------------------------------
   bond creation at the start of the first run, from the positions of all atoms
   (gathered on every rank, so no ghost cutoff is needed yet)
------------------------------------------------------------------------- */

void FixBondTimoshenko::create_bonds() {
  const int nlocal = atom->nlocal;
  int nprocs = comm->nprocs;
  std::vector<double> mine(6 * nlocal);
  for (int i = 0; i < nlocal; i++) {
    mine[6 * i] = atom->tag[i];
    for (int c = 0; c < 3; c++) mine[6 * i + 1 + c] = atom->x[i][c];
    mine[6 * i + 4] = atom->radius[i];
    mine[6 * i + 5] = atom->rmass[i];
  }
  std::vector<int> counts(nprocs), displs(nprocs);
  int n6 = 6 * nlocal;
  MPI_Allgather(&n6, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  int total = 0;
  for (int p = 0; p < nprocs; p++) { displs[p] = total; total += counts[p]; }
  std::vector<double> all(total);
  MPI_Allgatherv(mine.data(), n6, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, world);
  const int natoms = total / 6;
  int maxtag = 0;
  for (int k = 0; k < natoms; k++) maxtag = std::max(maxtag, static_cast<int>(all[6 * k]));
  std::vector<int> where(maxtag + 1, -1);
  for (int k = 0; k < natoms; k++) where[static_cast<int>(all[6 * k])] = k;

  // partners of each local atom: tag, section, and a hinge's released end (its atom ID, 0: none) and axis
  struct Partner {
    int tag, section, released;
    double axis[3];
  };
  std::vector<std::vector<Partner> > partners(nlocal);
  const int W = 7;  // a pairs row as numbers: smaller ID, larger ID, section, released ID, axis (3)
  if (!pairs_file_.empty()) {
    const long long nsec = static_cast<long long>(sections_.size());
    std::string bad;
    const std::vector<double> rows = tbbm_rows::broadcast(pairs_file_, world,
        [&](const std::vector<std::string> &w, std::vector<double> &out) -> std::string {
          long long a, b, sec = 0, released = 0;
          double axis[3] = {0.0, 0.0, 0.0};
          if (w.size() >= 3 && (!parse_int(w[2].c_str(), sec) || sec < 0 || sec >= nsec))
            return "section " + w[2] + " does not exist (sections 0 to " + std::to_string(nsec - 1) +
                   ": the fix's own and the sections file's)";
          if ((w.size() != 2 && w.size() != 3 && w.size() != 7) || !parse_int(w[0].c_str(), a) ||
              !parse_int(w[1].c_str(), b))
            return "expected two atom IDs, an optional section and an optional hinge (released ID, axis)";
          if (a < 1 || b < 1 || a > maxtag || b > maxtag || where[a] < 0 || where[b] < 0)
            return "atom ID " + w[0] + " or " + w[1] + " does not exist";
          if (a == b) return "bonds atom " + w[0] + " to itself";
          if (w.size() == 7) {
            if (!parse_int(w[3].c_str(), released) || (released != a && released != b))
              return "hinge: released end " + w[3] + " is neither " + w[0] + " nor " + w[1];
            for (int c = 0; c < 3; c++)
              if (!parse_double(w[4 + c].c_str(), false, axis[c])) return "hinge axis " + w[4 + c] + " is not a finite number";
          }
          const double row[W] = {static_cast<double>(std::min(a, b)), static_cast<double>(std::max(a, b)),
                                 static_cast<double>(sec), static_cast<double>(released), axis[0], axis[1], axis[2]};
          out.insert(out.end(), row, row + W);
          return "";
        }, bad);
    if (!bad.empty()) illegal("pairs " + bad);
    const int nflat = static_cast<int>(rows.size());
    std::vector<long long> keys;
    for (int k = 0; k < nflat; k += W)
      keys.push_back(static_cast<long long>(rows[k]) * (maxtag + 1) + static_cast<long long>(rows[k + 1]));
    std::sort(keys.begin(), keys.end());
    if (std::adjacent_find(keys.begin(), keys.end()) != keys.end())
      illegal("pairs " + pairs_file_ + " repeats a bond");
    for (int k = 0; k < nflat; k += W) {
      for (int e = 0; e < 2; e++) {
        const int own = static_cast<int>(rows[k + e]), other = static_cast<int>(rows[k + 1 - e]);
        const int i = atom->map(own);
        if (i >= 0 && i < nlocal)
          partners[i].push_back(Partner{other, static_cast<int>(rows[k + 2]), static_cast<int>(rows[k + 3]),
                                        {rows[k + 4], rows[k + 5], rows[k + 6]}});
      }
    }
  } else {
    const double eta = params_.contact_radius_multiplier;
    for (int i = 0; i < nlocal; i++) {
      const double *xi = atom->x[i];
      for (int k = 0; k < natoms; k++) {
        int t = static_cast<int>(all[6 * k]);
        if (t == atom->tag[i]) continue;
        double dx = all[6 * k + 1] - xi[0], dy = all[6 * k + 2] - xi[1], dz = all[6 * k + 3] - xi[2];
        domain->minimum_image(dx, dy, dz);
        double reach = eta * (atom->radius[i] + all[6 * k + 4]);
        if (dx * dx + dy * dy + dz * dz <= reach * reach) partners[i].push_back(Partner{t, 0, 0, {0.0, 0.0, 0.0}});
      }
    }
  }

  // creation (section 1) on both atoms' copies; order: partners above, then below, ascending
  double longest = 0.0;
  int overflow = 0, failed = 0, crossing = 0;
  std::string why;
  for (int i = 0; i < nlocal; i++) {
    tab_[i][0] = 0.0;
    std::vector<Partner> &p = partners[i];
    const int own = atom->tag[i];
    std::sort(p.begin(), p.end(), [own](const Partner &pu, const Partner &pv) {
      const int u = pu.tag, v = pv.tag;
      bool au = u > own, av = v > own;
      if (au != av) return au;
      return u < v;
    });
    if (static_cast<int>(p.size()) > maxb_) { overflow = std::max(overflow, static_cast<int>(p.size())); continue; }
    for (const Partner &partner : p) {
      const int t = partner.tag;
      const TimoshenkoBeamBond &model = sections_[static_cast<size_t>(partner.section)];
      const int k = where[t];
      tbbm::ElementData ea, eb;
      ea.id = own + id_offset_;
      ea.position = v3(atom->x[i]);
      ea.radius = atom->radius[i];
      ea.mass = atom->rmass[i];
      double d[3] = {all[6 * k + 1] - atom->x[i][0], all[6 * k + 2] - atom->x[i][1], all[6 * k + 3] - atom->x[i][2]};
      domain->minimum_image(d);
      eb.id = t + id_offset_;
      eb.position = tbbm::Vec3{atom->x[i][0] + d[0], atom->x[i][1] + d[1], atom->x[i][2] + d[2]};
      if (!domain->xperiodic) eb.position[0] = all[6 * k + 1];
      if (!domain->yperiodic) eb.position[1] = all[6 * k + 2];
      if (!domain->zperiodic) eb.position[2] = all[6 * k + 3];
      eb.radius = all[6 * k + 4];
      eb.mass = all[6 * k + 5];
      double props[TimoshenkoBeamBond::kPropertySize] = {0};
      try {
        // canonical: smaller tag first (the core would swap anyway)
        if (own < t) model.initialiseBond(ea, eb, props);
        else model.initialiseBond(eb, ea, props);
        if (partner.released) {  // a hinge: the released end moment, on both atoms' copies alike
          const char end = partner.released == std::min(own, t) ? 'a' : 'b';
          const tbbm::Vec3 axis{partner.axis[0], partner.axis[1], partner.axis[2]};
          tbbm::releaseBondEnd(props, end, tbbm::bondBendingAxis(props, axis));
        }
      } catch (const std::exception &e) {
        failed = 1;
        why = std::string("bond ") + std::to_string(std::min(own, t)) + " " + std::to_string(std::max(own, t)) +
              ": " + e.what();
        continue;
      }
      add_record(i, t, props);
      const int jt = atom->map(t);
      if (own < t && !(jt >= 0 && jt < nlocal)) crossing++;  // partner owned by another rank
      longest = std::max(longest, props[TimoshenkoBeamBond::kLength0]);
    }
  }
  int any;
  MPI_Allreduce(&overflow, &any, 1, MPI_INT, MPI_MAX, world);
  if (any) {
    std::string msg = "max_bonds " + std::to_string(maxb_) + " is too small: an atom has " + std::to_string(any) + " bonds";
    illegal(msg);
  }
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, world);
  if (any) {
    if (failed) error->one(FLERR, ("Fix bond/timoshenko: cannot create " + why).c_str());
    MPI_Barrier(world);
    error->all(FLERR, "Fix bond/timoshenko: bond creation failed");
  }
  MPI_Allreduce(&longest, &longest_, 1, MPI_DOUBLE, MPI_MAX, world);
  version_++;
  double counts_out[10];
  tally(counts_out);
  int crossing_all = 0;
  MPI_Allreduce(&crossing, &crossing_all, 1, MPI_INT, MPI_SUM, world);
  if (comm->me == 0) {
    char line[256];
    snprintf(line, sizeof line, "fix bond/timoshenko: %.0f bonds created (longest %.6g m), %d across processors\n",
             counts_out[0], longest_, crossing_all);
    if (screen) fputs(line, screen);
    if (logfile) fputs(line, logfile);
  }
}

int FixBondTimoshenko::bond_slot(int i, int partner) const {
  const int n = static_cast<int>(tab_[i][0]);
  for (int s = 0; s < n; s++)
    if (static_cast<int>(record(i, s)[0]) == partner) return s;
  return -1;
}

void FixBondTimoshenko::add_record(int i, int partner_tag, const double *props) {
  int n = static_cast<int>(tab_[i][0]);
  double *rec = &tab_[i][1 + n * REC];
  rec[0] = partner_tag;
  memcpy(rec + 1, props, sizeof(double) * TimoshenkoBeamBond::kPropertySize);
  rec[1 + TimoshenkoBeamBond::kPropertySize] = NAN;  // failure time
  for (int c = 0; c < 3; c++) rec[2 + TimoshenkoBeamBond::kPropertySize + c] = NAN;
  tab_[i][0] = n + 1;
}

/* ----------------------------------------------------------------------
   setup: apply the stored loads (no increment), so a run start does not step a bond twice
------------------------------------------------------------------------- */

void FixBondTimoshenko::apply_stored(int i) {
  const int n = static_cast<int>(tab_[i][0]);
  const int own = atom->tag[i];
  for (int k = 0; k < n; k++) {
    const double *rec = &tab_[i][1 + k * REC];
    const double *p = rec + 1;
    if (p[TimoshenkoBeamBond::kFailure] != 0.0 || p[TimoshenkoBeamBond::kLength0] == 0.0) continue;
    const double *Q = p + TimoshenkoBeamBond::kFrame;
    const double *F = p + TimoshenkoBeamBond::kForceLocal + (own < static_cast<int>(rec[0]) ? 0 : 6);
    for (int c = 0; c < 3; c++) {
      atom->f[i][c] -= Q[c] * F[0] + Q[3 + c] * F[1] + Q[6 + c] * F[2];
      atom->torque[i][c] -= Q[c] * F[3] + Q[3 + c] * F[4] + Q[6 + c] * F[5];
    }
  }
}

void FixBondTimoshenko::setup(int) {
  invalidate_list();  // the tables hold the state here (post_run, restart or creation)
  for (int i = 0; i < atom->nlocal; i++) apply_stored(i);
  version_++;
  build_list();
  refresh_peratom();
  if (local_every_ > 0 && update->ntimestep % local_every_ == 0) refresh_local();
}

/* ----------------------------------------------------------------------
   the flat bond list: tables -> list when atom indices change, list -> tables before they do
------------------------------------------------------------------------- */

void FixBondTimoshenko::sync_tables() {
  if (!dirty_) return;
  const int P = TimoshenkoBeamBond::kPropertySize;
  const size_t nb = end_a_.size();
  for (size_t k = 0; k < nb; k++) {
    const Ends &e = ends_[k];
    const double *p = &props_[k * P];
    if (e.atom_a >= 0) memcpy(record(e.atom_a, e.slot_a) + 1, p, sizeof(double) * P);
    if (e.atom_b >= 0) memcpy(record(e.atom_b, e.slot_b) + 1, p, sizeof(double) * P);
  }
  dirty_ = 0;
}

void FixBondTimoshenko::invalidate_list() {
  sync_tables();  // while the list's atom indices still hold
  list_valid_ = 0;
  peratom_valid_ = 0;
  version_++;
}

void FixBondTimoshenko::setup_pre_exchange() { invalidate_list(); }
void FixBondTimoshenko::pre_exchange() { invalidate_list(); }
void FixBondTimoshenko::pre_neighbor() { invalidate_list(); }

// The bonds this rank computes, in the order of the local atoms and their records: a bond
// between two local atoms once (at the first of its two records), a bond to a ghost once for
// its local end. Only intact bonds; `closest_image` picks the partner image. A bond between two
// local atoms that see each other through other images (periodic boxes) is computed once per
// end, each with its own image, as before the batch kernel.
void FixBondTimoshenko::build_list() {
  sync_tables();
  const int P = TimoshenkoBeamBond::kPropertySize;
  const int nlocal = atom->nlocal, nghost = atom->nghost;
  end_a_.clear();
  end_b_.clear();
  props_.clear();
  ends_.clear();
  ghost_src_.clear();
  slot_bond_.assign(static_cast<size_t>(nlocal) * maxb_, -1);
  intact_bits_.assign(static_cast<size_t>(nlocal), 0);
  for (int i = 0; i < nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    for (int s = 0; s < n; s++)
      if (record(i, s)[1 + TimoshenkoBeamBond::kFailure] == 0.0) intact_bits_[static_cast<size_t>(i)] |= std::uint64_t(1) << s;
  }
  std::vector<int> ghost_dense(nghost, -1);
  auto dense = [&](int j) -> int {
    if (j < nlocal) return j;
    int &d = ghost_dense[j - nlocal];
    if (d < 0) {
      d = nlocal + static_cast<int>(ghost_src_.size());
      ghost_src_.push_back(j);
    }
    return d;
  };
  for (int i = 0; i < nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    const int own = atom->tag[i];
    for (int s = 0; s < n; s++) {
      const double *rec = record(i, s);
      const double *p = rec + 1;
      if (p[TimoshenkoBeamBond::kFailure] != 0.0 || p[TimoshenkoBeamBond::kLength0] == 0.0) continue;
      if (slot_bond_[static_cast<size_t>(i) * maxb_ + s] >= 0) continue;  // listed from the partner's record
      const int other = static_cast<int>(rec[0]);
      int j = atom->map(other);
      if (j < 0) {
        char msg[256];
        snprintf(msg, sizeof msg,
                 "Fix bond/timoshenko: partner %d of atom %d is not on this processor (ghost cutoff too small: "
                 "`communicate single cutoff` >= 2 x longest bond)", other, own);
        error->one(FLERR, msg);
      }
      j = domain->closest_image(i, j);
      int jslot = -1;  // the partner's record of this bond, when one evaluation serves both ends
      if (j < nlocal && domain->closest_image(j, i) == i) {
        const int m = static_cast<int>(tab_[j][0]);
        for (int t = 0; t < m; t++) {
          const double *q = record(j, t);
          if (static_cast<int>(q[0]) == own && q[1 + TimoshenkoBeamBond::kFailure] == 0.0 &&
              slot_bond_[static_cast<size_t>(j) * maxb_ + t] < 0) {
            jslot = t;
            break;
          }
        }
      }
      const int k = static_cast<int>(end_a_.size());
      const bool own_is_a = own < other;
      Ends e;
      if (own_is_a) {
        end_a_.push_back(i);
        end_b_.push_back(dense(j));
        e = Ends{i, s, jslot >= 0 ? j : -1, jslot};
      } else {
        end_a_.push_back(dense(j));
        end_b_.push_back(i);
        e = Ends{jslot >= 0 ? j : -1, jslot, i, s};
      }
      ends_.push_back(e);
      props_.insert(props_.end(), p, p + P);
      slot_bond_[static_cast<size_t>(i) * maxb_ + s] = k;
      if (jslot >= 0) slot_bond_[static_cast<size_t>(j) * maxb_ + jslot] = k;
    }
  }
  // each local atom's bonds in the order of its records (the order the loads are summed in)
  inc_start_.assign(nlocal + 1, 0);
  inc_.clear();
  for (int i = 0; i < nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    for (int s = 0; s < n; s++) {
      const int k = slot_bond_[static_cast<size_t>(i) * maxb_ + s];
      if (k < 0) continue;
      const Ends &e = ends_[k];
      inc_.push_back(2 * k + ((e.atom_a == i && e.slot_a == s) ? 0 : 1));
    }
    inc_start_[i + 1] = static_cast<int>(inc_.size());
  }
  loads_.assign(end_a_.size(), tbbm::BondLoads{});
  bodies_.resize(static_cast<size_t>(nlocal) + ghost_src_.size());
  list_nlocal_ = nlocal;
  list_nghost_ = nghost;
  list_valid_ = 1;
  dirty_ = 0;
}

/* ----------------------------------------------------------------------
   one step of every bond of every local atom (section 2)
------------------------------------------------------------------------- */

void FixBondTimoshenko::post_force(int) {
  tbbm_timer::Scope timed(hook_seconds_);
  released_ = 0.0;
  version_++;
  if (!list_valid_ || list_nlocal_ != atom->nlocal || list_nghost_ != atom->nghost) build_list();
  const double dt = update->dt;
  const double t = (update->ntimestep - 1) * dt;  // constant dt (checked by tbbm/leapfrog)
  double **x = atom->x, **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  const int nlocal = atom->nlocal;

  // body states at step n (x) and n-1/2 (v, omega): locals by index, then the ghosts the list uses
  tbbm::BodyState *body = bodies_.data();
  for (int i = 0; i < nlocal; i++) {
    tbbm::BodyState &b = body[i];
    for (int c = 0; c < 3; c++) {
      b.position[c] = x[i][c];
      b.velocity[c] = v[i][c];
      b.angular_velocity[c] = omega[i][c];
    }
  }
  const int ng = static_cast<int>(ghost_src_.size());
  for (int g = 0; g < ng; g++) {
    const int j = ghost_src_[g];
    tbbm::BodyState &b = body[nlocal + g];
    for (int c = 0; c < 3; c++) {
      b.position[c] = x[j][c];
      b.velocity[c] = v[j][c];
      b.angular_velocity[c] = omega[j][c];
    }
  }

  const size_t nb = end_a_.size();
  tbbm::BondList list;
  list.end_a = end_a_.data();
  list.end_b = end_b_.data();
  list.props = props_.data();
  list.loads = loads_.data();
  failed_.clear();
  if (nb) bond_.calculateForces(body, list, 0, nb, dt, &failed_);
  dirty_ = 1;
  if (!failed_.empty()) peratom_valid_ = 0;

  // bonds that broke in this step: failure record on this rank's copies, released energy once
  const int P = TimoshenkoBeamBond::kPropertySize;
  for (size_t k : failed_) {
    const Ends &e = ends_[k];
    const double *p = &props_[k * P];
    const double *xa = body[end_a_[k]].position, *xb = body[end_b_[k]].position;
    for (int side = 0; side < 2; side++) {
      const int a = side ? e.atom_b : e.atom_a, sl = side ? e.slot_b : e.slot_a;
      if (a < 0) continue;
      double *rec = record(a, sl);
      memcpy(rec + 1, p, sizeof(double) * P);
      intact_bits_[static_cast<size_t>(a)] &= ~(std::uint64_t(1) << sl);
      rec[1 + P] = t;
      for (int c = 0; c < 3; c++) rec[2 + P + c] = 0.5 * (xa[c] + xb[c]);
    }
    if (e.atom_a >= 0)  // the smaller-tag end is local here: count the bond once
      released_ += tbbm::bondEnergy(p + TimoshenkoBeamBond::kForceLocal, p + TimoshenkoBeamBond::kStiffness).total;
  }

  // loads on the local atoms, each atom's bonds in record order (bonds broken since the list
  // was built carry zero loads)
  const tbbm::BondLoads *L = loads_.data();
  const int *inc = inc_.data();
  for (int i = 0; i < nlocal; i++) {
    // six scalars, so that the sums stay in registers (x - y is x + (-y): the old f += -f_a)
    double f0 = f[i][0], f1 = f[i][1], f2 = f[i][2], t0 = torque[i][0], t1 = torque[i][1], t2 = torque[i][2];
    for (int m = inc_start_[i]; m < inc_start_[i + 1]; m++) {
      const tbbm::BondLoads &l = L[inc[m] >> 1];
      const double *tq = (inc[m] & 1) ? l.torque_b : l.torque_a;
      if (inc[m] & 1) {
        f0 -= l.force_a[0]; f1 -= l.force_a[1]; f2 -= l.force_a[2];
      } else {
        f0 += l.force_a[0]; f1 += l.force_a[1]; f2 += l.force_a[2];
      }
      t0 += tq[0]; t1 += tq[1]; t2 += tq[2];
    }
    f[i][0] = f0; f[i][1] = f1; f[i][2] = f2;
    torque[i][0] = t0; torque[i][1] = t1; torque[i][2] = t2;
  }
}

// this step's loads: bonds acting in the step, each once, from the rank of its smaller-tag atom,
// summed in atom and record order
tbbm::UnbalancedForce FixBondTimoshenko::step_scale() const {
  tbbm::UnbalancedForce scale;
  if (!list_valid_) return scale;
  const int P = TimoshenkoBeamBond::kPropertySize;
  const int nlocal = std::min(atom->nlocal, list_nlocal_);
  for (int i = 0; i < nlocal; i++)
    for (int m = inc_start_[i]; m < inc_start_[i + 1]; m++) {
      if (inc_[m] & 1) continue;  // atom i is end b: counted by end a
      const int k = inc_[m] >> 1;
      if (props_[static_cast<size_t>(k) * P + TimoshenkoBeamBond::kFailure] != 0.0) continue;
      const double *fa = loads_[k].force_a;
      scale.addInteraction(std::sqrt(fa[0] * fa[0] + fa[1] * fa[1] + fa[2] * fa[2]));
    }
  return scale;
}

// the same bonds' end-a moments in their local frame (the reference's |force_local[3:6]| of the intact bonds)
double FixBondTimoshenko::step_moment_scale() const {
  double sum = 0.0;
  if (!list_valid_) return sum;
  const int P = TimoshenkoBeamBond::kPropertySize;
  const int nlocal = std::min(atom->nlocal, list_nlocal_);
  for (int i = 0; i < nlocal; i++)
    for (int m = inc_start_[i]; m < inc_start_[i + 1]; m++) {
      if (inc_[m] & 1) continue;
      const double *p = &props_[static_cast<size_t>(inc_[m] >> 1) * P];
      if (p[TimoshenkoBeamBond::kFailure] != 0.0) continue;
      const double *M = p + TimoshenkoBeamBond::kForceLocal + 3;
      sum += std::sqrt(M[0] * M[0] + M[1] * M[1] + M[2] * M[2]);
    }
  return sum;
}

void FixBondTimoshenko::end_of_step() {
  if (!peratom_valid_) refresh_peratom();
  if (local_every_ > 0 && update->ntimestep % local_every_ == 0) refresh_local();
  if (every_ > 0 && !bond_file_.empty() && update->ntimestep % every_ == 0) write_bond_file(bond_file_.c_str());
}

/* ----------------------------------------------------------------------
   output
------------------------------------------------------------------------- */

void FixBondTimoshenko::tally(double *out) {
  // this rank's part is kept until its bond state or atom order changes; the sum is collective
  // every time, so all ranks call MPI_Allreduce alike
  double *loc = tally_loc_;
  if (tally_version_ == version_) {
    MPI_Allreduce(loc, out, 10, MPI_DOUBLE, MPI_SUM, world);
    return;
  }
  for (int k = 0; k < 10; k++) loc[k] = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    const int own = atom->tag[i];
    for (int k = 0; k < n; k++) {
      const double *rec = &tab_[i][1 + k * REC];
      if (own > static_cast<int>(rec[0])) continue;  // each bond once
      const double *p = props_of(i, k);
      const int mode = static_cast<int>(p[TimoshenkoBeamBond::kFailure]);
      loc[0] += 1;
      if (mode == 0) {
        loc[1] += 1;
        tbbm::BondEnergy e = tbbm::bondEnergy(p + TimoshenkoBeamBond::kForceLocal, p + TimoshenkoBeamBond::kStiffness);
        loc[6] += e.total;
        loc[7] += e.axial;
        loc[8] += e.twist;
        loc[9] += e.bending;
      } else {
        loc[2] += 1;
        if (mode >= 1 && mode <= 3) loc[2 + mode] += 1;
      }
    }
  }
  tally_version_ = version_;
  MPI_Allreduce(loc, out, 10, MPI_DOUBLE, MPI_SUM, world);
}

// each owned atom's bonds by state, from its own records (a bond to an atom of another rank is in
// this atom's table too, broken on both ranks in the same step), so ghosts are never read
void FixBondTimoshenko::refresh_peratom() {
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) {
    double *row = peratom_[i];
    for (int c = 0; c < NPERATOM; c++) row[c] = 0.0;
    const int n = static_cast<int>(tab_[i][0]);
    for (int s = 0; s < n; s++) {
      const int mode = static_cast<int>(props_of(i, s)[TimoshenkoBeamBond::kFailure]);
      if (mode >= 0 && mode < NPERATOM) row[mode] += 1.0;
    }
  }
  peratom_valid_ = 1;
}

double FixBondTimoshenko::compute_scalar() {
  double out[10];
  tally(out);
  return out[6];
}

double FixBondTimoshenko::compute_vector(int n) {
  tally(vec_);
  return (n >= 0 && n < nvec_) ? vec_[n] : 0.0;
}

double FixBondTimoshenko::energy_total() {
  double out[10];
  tally(out);
  return out[6];
}

int FixBondTimoshenko::broken_total() {
  double out[10];
  tally(out);
  return static_cast<int>(out[2]);
}

void FixBondTimoshenko::refresh_local() {
  int rows = 0;
  for (int i = 0; i < atom->nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    for (int k = 0; k < n; k++)
      if (atom->tag[i] < static_cast<int>(tab_[i][1 + k * REC])) rows++;
  }
  if (rows > maxlocal_) {
    maxlocal_ = std::max(rows, 2 * maxlocal_);
    memory->destroy(array_local);
    memory->create(array_local, maxlocal_, NLOCALCOLS, "bond/timoshenko:array_local");
  }
  int r = 0;
  for (int i = 0; i < atom->nlocal; i++) {
    const int n = static_cast<int>(tab_[i][0]);
    for (int k = 0; k < n; k++) {
      const double *rec = &tab_[i][1 + k * REC];
      if (atom->tag[i] > static_cast<int>(rec[0])) continue;
      const double *p = props_of(i, k);
      double *row = array_local[r++];
      const int mode = static_cast<int>(p[TimoshenkoBeamBond::kFailure]);
      row[0] = atom->tag[i];
      row[1] = rec[0];
      row[2] = mode == 0 ? 1.0 : 0.0;
      row[3] = mode;
      row[4] = rec[1 + TimoshenkoBeamBond::kPropertySize];
      for (int c = 0; c < 3; c++) row[5 + c] = rec[2 + TimoshenkoBeamBond::kPropertySize + c];
      for (int c = 0; c < 12; c++) row[8 + c] = p[TimoshenkoBeamBond::kForceLocal + c];
      const tbbm::BondStresses st = tbbm::bondStresses(p);  // current ones, also where the step skipped them
      row[20] = st.tensile; row[21] = st.compressive; row[22] = st.shear;
      for (int c = 0; c < 3; c++) row[23 + c] = p[TimoshenkoBeamBond::kStrength + c];
      row[26] = mode == 0 ? tbbm::bondEnergy(p + TimoshenkoBeamBond::kForceLocal, p + TimoshenkoBeamBond::kStiffness).total : 0.0;
      row[27] = p[TimoshenkoBeamBond::kLength0];
    }
  }
  nlocal_rows_ = rows;
  size_local_rows = rows;
}

// one line per bond, sorted by (i, j); collective
void FixBondTimoshenko::write_bond_file(const char *path) {
  refresh_local();
  int nmine = nlocal_rows_ * NLOCALCOLS;
  std::vector<double> mine(nmine > 0 ? nmine : 1);
  for (int r = 0; r < nlocal_rows_; r++)
    for (int c = 0; c < NLOCALCOLS; c++) mine[r * NLOCALCOLS + c] = array_local[r][c];
  int nprocs = comm->nprocs;
  std::vector<int> counts(nprocs), displs(nprocs);
  MPI_Gather(&nmine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  int total = 0;
  if (comm->me == 0)
    for (int p = 0; p < nprocs; p++) { displs[p] = total; total += counts[p]; }
  std::vector<double> all(total > 0 ? total : 1);
  MPI_Gatherv(mine.data(), nmine, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, world);
  int ok = 1;
  if (comm->me == 0) {
    const int nrows = total / NLOCALCOLS;
    std::vector<int> order(nrows);
    for (int r = 0; r < nrows; r++) order[r] = r;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      if (all[a * NLOCALCOLS] != all[b * NLOCALCOLS]) return all[a * NLOCALCOLS] < all[b * NLOCALCOLS];
      return all[a * NLOCALCOLS + 1] < all[b * NLOCALCOLS + 1];
    });
    FILE *fp = fopen(path, "w");
    if (!fp) ok = 0;
    else {
      fprintf(fp, "# fix bond/timoshenko %s step %lld time %.17g bonds %d\n", id,
              static_cast<long long>(update->ntimestep), update->ntimestep * update->dt, nrows);
      fprintf(fp, "# i j intact failure failure_time failure_pos(3) force_local(12) stress(3) strength(3) "
                  "energy length0\n");
      for (int r : order) {
        const double *row = &all[r * NLOCALCOLS];
        fprintf(fp, "%d %d %d %s", static_cast<int>(row[0]), static_cast<int>(row[1]), static_cast<int>(row[2]),
                MODE[std::min(3, std::max(0, static_cast<int>(row[3])))]);
        for (int c = 4; c < NLOCALCOLS; c++) fprintf(fp, " %.17g", row[c]);
        fputc('\n', fp);
      }
      fclose(fp);
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, (std::string("Fix bond/timoshenko: cannot write ") + path).c_str());
}

int FixBondTimoshenko::modify_param(int narg, char **arg) {
  if (strcmp(arg[0], "write") == 0) {
    if (narg < 2) error->all(FLERR, "Illegal fix_modify command: write needs a file name");
    write_bond_file(arg[1]);
    return 2;
  }
  return 0;
}

/* ----------------------------------------------------------------------
   per-atom tables: grow, copy, exchange, restart
------------------------------------------------------------------------- */

void FixBondTimoshenko::grow_arrays(int nmax) {
  memory->grow(tab_, nmax, width_, "bond/timoshenko:tab");
  memory->grow(peratom_, nmax, NPERATOM, "bond/timoshenko:peratom");
  array_atom = peratom_;
  peratom_valid_ = 0;
}

void FixBondTimoshenko::copy_arrays(int i, int j, int) {
  invalidate_list();
  const int n = static_cast<int>(tab_[i][0]);
  memcpy(tab_[j], tab_[i], sizeof(double) * (1 + n * REC));
}

void FixBondTimoshenko::set_arrays(int i) {
  invalidate_list();
  tab_[i][0] = 0.0;
}

int FixBondTimoshenko::pack_exchange(int i, double *buf) {
  invalidate_list();
  const int n = static_cast<int>(tab_[i][0]);
  memcpy(buf, tab_[i], sizeof(double) * (1 + n * REC));
  return 1 + n * REC;
}

int FixBondTimoshenko::unpack_exchange(int nlocal, double *buf) {
  invalidate_list();
  const int n = static_cast<int>(buf[0]);
  memcpy(tab_[nlocal], buf, sizeof(double) * (1 + n * REC));
  return 1 + n * REC;
}

int FixBondTimoshenko::pack_restart(int i, double *buf) {
  sync_tables();
  const int n = static_cast<int>(tab_[i][0]);
  buf[0] = 2 + n * REC;
  memcpy(buf + 1, tab_[i], sizeof(double) * (1 + n * REC));
  return 2 + n * REC;
}

void FixBondTimoshenko::unpack_restart(int nlocal, int nth) {
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  const int n = static_cast<int>(extra[nlocal][m]);
  if (n > maxb_) error->one(FLERR, "Fix bond/timoshenko: restart holds more bonds per atom than max_bonds");
  invalidate_list();
  memcpy(tab_[nlocal], &extra[nlocal][m], sizeof(double) * (1 + n * REC));
}

int FixBondTimoshenko::size_restart(int i) {
  return 2 + static_cast<int>(tab_[i][0]) * REC;
}

int FixBondTimoshenko::maxsize_restart() {
  return 2 + maxb_ * REC;
}

void FixBondTimoshenko::write_restart(FILE *fp) {
  if (comm->me == 0) {
    double list[4] = {static_cast<double>(created_), longest_, static_cast<double>(maxb_), static_cast<double>(REC)};
    int size = sizeof(list);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), 4, fp);
  }
}

void FixBondTimoshenko::restart(char *buf) {
  const double *list = reinterpret_cast<const double *>(buf);
  if (static_cast<int>(list[3]) != REC)
    error->all(FLERR, "Fix bond/timoshenko: restart file written with another bond record layout");
  if (static_cast<int>(list[2]) > maxb_) {
    std::string msg = "max_bonds " + std::to_string(maxb_) + " is smaller than the restart file's " +
                      std::to_string(static_cast<int>(list[2]));
    illegal(msg);
  }
  created_ = static_cast<int>(list[0]);
  longest_ = list[1];
}

double FixBondTimoshenko::memory_usage() {
  return static_cast<double>(atom->nmax) * (width_ + NPERATOM) * sizeof(double) +
         static_cast<double>(maxlocal_) * NLOCALCOLS * sizeof(double) +
         static_cast<double>(props_.capacity()) * sizeof(double) +
         static_cast<double>(loads_.capacity()) * sizeof(tbbm::BondLoads) +
         static_cast<double>(ends_.capacity()) * sizeof(Ends) +
         static_cast<double>(end_a_.capacity() + end_b_.capacity()) * sizeof(std::int32_t) +
         static_cast<double>(bodies_.capacity()) * sizeof(tbbm::BodyState) +
         static_cast<double>(inc_.capacity() + inc_start_.capacity() + slot_bond_.capacity() + ghost_src_.capacity()) *
             sizeof(int);
}
