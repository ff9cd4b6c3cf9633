/* fix tbbm/contacts: see fix_tbbm_contacts.h and doc/fix_tbbm_contacts.md.

   Where the contact state lives: a contact is stored twice, once in the per-atom table of each of
   its two atoms (record: partner tag, the core's properties), sorted by partner tag; the tables
   travel with the atoms (exchange, restart). As in fix bond/timoshenko, the rank that owns an
   atom computes all of that atom's contacts, with the partner as a local or ghost atom, and applies
   only its own atoms' loads: a pair of two local atoms once (both ends), a pair with a ghost once
   on each of the two ranks (each its own end). The core computes a pair in canonical order
   (smaller ID first) from identical inputs on both ranks (ghost x, v, omega are exact copies with
   `communicate single vel yes`), and each atom's contact loads are added in the order of the
   partner tags, so the forces do not depend on the processor split (no reverse communication).

   Candidate pairs: all pairs closer than r_i + r_j + 2 skin, found with a cell list over the local
   and ghost atoms whenever atom indices may have changed (re-neighbouring, exchange, a new run).
   LIGGGHTS re-neighbours before any atom has moved skin/2 from where it was at the last
   re-neighbouring, so between two re-neighbourings each atom stays within skin of any position it
   had in that interval, and no pair outside the list can touch.

   Timing: this fix computes in pre_force, before the post_force of fix bond/timoshenko, so it sees
   the bonds as they were after the previous step: a bond that breaks in step n (and applies no
   force in that step) gets its contact from step n + 1, as in the YADE plugin. */

#include "fix_tbbm_contacts.h"
#include "tbbm_timer.h"
#include "tbbm_parse.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix_bond_timoshenko.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;
using tbbm::HertzMindlinContact;

namespace {

using tbbm_parse::to_int;
using tbbm_parse::to_number;

const int NLOCALCOLS = 8;  // tag_a tag_b force_on_b(3) overlap normal_force kind

// keyword of this fix for a key of the core's ParameterError ("contact.young" -> young)
std::string keyword_of(const std::string &key) {
  return key.compare(0, 8, "contact.") == 0 ? key.substr(8) : key;
}

}  // namespace

FixTbbmContacts::FixTbbmContacts(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), bonds_(NULL), maxc_(16), width_(0), tab_(NULL), local_every_(0), rmax_(0.0),
      valid_(0), work_(0.0), stored_(0.0), eval_step_(-1), total_step_(-2),
      nrows_(0), maxrows_(0) {
  for (int k = 0; k < 4; k++) counts_[k] = totals_[k] = 0.0;
  // the masses are the atoms' rmass: the core's density (used only for a zero mass) is a placeholder
  material_.density = 1.0;
  material_.young = material_.poisson = material_.friction = NAN;
  material_.rolling_friction = 0.0;
  material_.restitution = 1.0;
  parse(narg, arg);
  try {
    law_.setup(material_);
  } catch (const tbbm::ParameterError &e) {
    illegal(keyword_of(e.key()) + " " + e.value() + " (" + e.what() + ")");
  }
  if (!has_type_material_.empty()) {
    // every type's material checked alone (its keyword named), then one model per ordered pair of types
    const int nt = atom->ntypes;
    for (int t = 1; t <= nt; t++) {
      if (!has_type_material_[t]) {
        type_material_[t] = material_;
        continue;
      }
      tbbm::HertzMindlinContact probe;
      try {
        probe.setup(type_material_[t]);
      } catch (const tbbm::ParameterError &e) {
        illegal("type_material " + std::to_string(t) + " " + keyword_of(e.key()) + " " + e.value() + " (" + e.what() + ")");
      }
    }
    laws_.resize(static_cast<size_t>(nt + 1) * static_cast<size_t>(nt + 1));
    for (int ti = 1; ti <= nt; ti++)
      for (int tj = 1; tj <= nt; tj++)
        laws_[static_cast<size_t>(ti) * (nt + 1) + tj].setup(type_material_[ti], type_material_[tj]);
  }

  restart_global = 1;
  restart_peratom = 1;
  vector_flag = 1;
  size_vector = 4;
  global_freq = 1;
  extvector = 1;
  local_flag = local_every_ > 0 ? 1 : 0;
  size_local_rows = 0;
  size_local_cols = NLOCALCOLS;
  local_freq = local_every_ > 0 ? local_every_ : 1;
  array_local = NULL;

  // per-atom output f_ID[1..3]: each atom's contact force of the step, for records that read the
  // contacts' push on a node set (evaluated every step, so dumps may read it at any step)
  peratom_flag = 1;
  size_peratom_cols = 3;
  peratom_freq = 1;
  cf_ = NULL;

  width_ = 1 + maxc_ * REC;
  comm->maxexchange_fix += width_;
  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
  for (int i = 0; i < atom->nlocal; i++) {
    tab_[i][0] = 0.0;
    cf_[i][0] = cf_[i][1] = cf_[i][2] = 0.0;
  }
}

FixTbbmContacts::~FixTbbmContacts() {
  atom->delete_callback(id, 0);
  atom->delete_callback(id, 1);
  memory->destroy(tab_);
  memory->destroy(cf_);
  memory->destroy(array_local);
  law_.stopping();
  for (auto &l : laws_) l.stopping();
}

int FixTbbmContacts::setmask() { return PRE_EXCHANGE | PRE_NEIGHBOR | PRE_FORCE; }

void FixTbbmContacts::illegal(const std::string &what) {
  std::string msg = "Illegal fix tbbm/contacts command: " + what;
  error->all(FLERR, msg.c_str());
  throw std::runtime_error(msg);  // not reached: error->all exits
}

void FixTbbmContacts::parse(int narg, char **arg) {
  int iarg = 3;
  while (iarg < narg) {
    const std::string k(arg[iarg]);
    if (iarg + 1 >= narg) illegal(k + " needs 1 value");
    const char *val = arg[iarg + 1];
    if (k == "member_types") {
      long long n;
      if (!to_int(val, n) || n < 0 || iarg + 1 + n >= narg)
        illegal("member_types needs a count and that many atom types");
      for (long long m = 0; m < n; m++) {
        long long t;
        const char *w = arg[iarg + 2 + m];
        if (!to_int(w, t) || t < 1 || t > atom->ntypes)
          illegal("member_types " + std::string(w) + " is not an atom type (1 to " + std::to_string(atom->ntypes) + ")");
        if (static_cast<long long>(member_type_.size()) <= t) member_type_.resize(static_cast<size_t>(t) + 1, 0);
        member_type_[static_cast<size_t>(t)] = 1;
      }
      iarg += 2 + static_cast<int>(n);
      continue;
    }
    if (k == "type_material") {
      static const char *const names[5] = {"young", "poisson", "friction", "rolling_friction", "restitution"};
      const std::string form = "type_material needs T young E poisson nu friction mu rolling_friction mr restitution e";
      if (iarg + 12 > narg) illegal(form);
      long long t;
      if (!to_int(val, t) || t < 1 || t > atom->ntypes)
        illegal("type_material " + std::string(val) + " is not an atom type (1 to " + std::to_string(atom->ntypes) + ")");
      if (has_type_material_.empty()) {
        has_type_material_.assign(static_cast<size_t>(atom->ntypes) + 1, 0);
        type_material_.assign(static_cast<size_t>(atom->ntypes) + 1, material_);
      }
      if (has_type_material_[t]) illegal("type_material " + std::string(val) + " is given twice");
      tbbm::ContactMaterial m = material_;
      m.density = 1.0;  // the masses are the atoms' rmass
      double *fields[5] = {&m.young, &m.poisson, &m.friction, &m.rolling_friction, &m.restitution};
      for (int q = 0; q < 5; q++) {
        const char *key = arg[iarg + 2 + 2 * q], *value = arg[iarg + 3 + 2 * q];
        if (std::string(key) != names[q])
          illegal("type_material " + std::string(val) + ": " + key + " where " + names[q] + " belongs (" + form + ")");
        if (!to_number(value, *fields[q]))
          illegal("type_material " + std::string(val) + " " + names[q] + " " + value + " is not a finite number");
      }
      type_material_[t] = m;
      has_type_material_[t] = 1;
      iarg += 12;
      continue;
    }
    if (k == "young" || k == "poisson" || k == "friction" || k == "rolling_friction" || k == "restitution") {
      double v;
      if (!to_number(val, v)) illegal(k + " " + val + " is not a finite number");
      if (k == "young") material_.young = v;
      else if (k == "poisson") material_.poisson = v;
      else if (k == "friction") material_.friction = v;
      else if (k == "rolling_friction") material_.rolling_friction = v;
      else material_.restitution = v;
    } else if (k == "bonds") {
      bonds_id_ = val;
    } else if (k == "max_contacts") {
      long long n;
      if (!to_int(val, n) || n < 1 || n > 64) illegal("max_contacts " + std::string(val) + " must be a whole number in [1, 64]");
      maxc_ = static_cast<int>(n);
    } else if (k == "local_every") {
      long long n;
      if (!to_int(val, n) || n < 0 || n > 2000000000)
        illegal("local_every " + std::string(val) + " must be a whole number >= 0");
      local_every_ = static_cast<int>(n);
    } else {
      illegal("unknown keyword " + k);
    }
    iarg += 2;
  }
  if (std::isnan(material_.young)) illegal("young is required");
  if (std::isnan(material_.poisson)) illegal("poisson is required");
  if (std::isnan(material_.friction)) illegal("friction is required");
}

void FixTbbmContacts::init() {
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix tbbm/contacts requires atom_style sphere (radius, rmass, omega, torque)");
  if (comm->ghost_velocity == 0)
    error->all(FLERR, "Fix tbbm/contacts requires ghost velocities: use `communicate single vel yes`");
  bonds_ = NULL;
  if (!bonds_id_.empty()) {
    const int k = modify->find_fix(bonds_id_.c_str());
    if (k < 0) illegal("bonds " + bonds_id_ + " is not a fix ID");
    if (strcmp(modify->fix[k]->style, "bond/timoshenko") != 0)
      illegal("bonds " + bonds_id_ + " is a fix " + modify->fix[k]->style + ", not bond/timoshenko");
    bonds_ = static_cast<FixBondTimoshenko *>(modify->fix[k]);
  }
  if (force->pair && comm->me == 0)
    error->warning(FLERR, "Fix tbbm/contacts: a pair style is defined too; its contacts act on top of this fix's");
  double r = 0.0;
  for (int i = 0; i < atom->nlocal; i++) r = std::max(r, atom->radius[i]);
  MPI_Allreduce(&r, &rmax_, 1, MPI_DOUBLE, MPI_MAX, world);
  law_.stopping();
  law_.starting();
  for (auto &l : laws_) {  // type 0 does not exist: its row and column stay unset
    l.stopping();
    if (l.isSetUp()) l.starting();
  }
  valid_ = 0;
}

void FixTbbmContacts::post_run() {
  // between runs, commands may move or delete atoms: candidates are rebuilt at the next run
  valid_ = 0;
  law_.stopping();
  for (auto &l : laws_) l.stopping();
}

void FixTbbmContacts::setup_pre_exchange() { valid_ = 0; }
void FixTbbmContacts::pre_exchange() { valid_ = 0; }
void FixTbbmContacts::setup_pre_neighbor() { valid_ = 0; }
void FixTbbmContacts::pre_neighbor() { valid_ = 0; }

double FixTbbmContacts::extend_cut_ghost() {
  // Comm adds one skin: ghosts to 2 r_max + 2 skin, the candidates' reach
  return 2.0 * rmax_ + neighbor->skin;
}

/* ----------------------------------------------------------------------
   candidate pairs: cell list over local and ghost atoms
------------------------------------------------------------------------- */

void FixTbbmContacts::build_candidates() {
  const int nlocal = atom->nlocal, nall = atom->nlocal + atom->nghost;
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *mask = atom->mask, *tag = atom->tag, *type = atom->type;
  const double margin = 2.0 * neighbor->skin;
  cand_.clear();
  valid_ = 1;
  if (nlocal == 0) return;
  double lo[3], hi[3], rm = 0.0;
  for (int c = 0; c < 3; c++) lo[c] = hi[c] = x[0][c];
  for (int i = 0; i < nall; i++) {
    for (int c = 0; c < 3; c++) {
      lo[c] = std::min(lo[c], x[i][c]);
      hi[c] = std::max(hi[c], x[i][c]);
    }
    rm = std::max(rm, radius[i]);
  }
  double cell = 2.0 * rm + margin;
  if (!(cell > 0)) cell = 1.0;
  long n[3];
  // at most a few cells per atom (a sparse cloud in a large box gets larger cells)
  for (;;) {
    for (int c = 0; c < 3; c++) n[c] = static_cast<long>((hi[c] - lo[c]) / cell) + 1;
    if (n[0] * n[1] * n[2] <= 8L * nall + 64) break;
    cell *= 2.0;
  }
  auto index = [&](const double *p, long *ix) {
    for (int c = 0; c < 3; c++) ix[c] = std::min(n[c] - 1, static_cast<long>((p[c] - lo[c]) / cell));
  };
  std::vector<int> head(static_cast<size_t>(n[0] * n[1] * n[2]), -1), next(nall, -1);
  for (int i = nall - 1; i >= 0; i--) {
    if (!(mask[i] & groupbit)) continue;
    long ix[3];
    index(x[i], ix);
    const long k = (ix[2] * n[1] + ix[1]) * n[0] + ix[0];
    next[i] = head[k];
    head[k] = i;
  }
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    long ix[3];
    index(x[i], ix);
    for (long dz = -1; dz <= 1; dz++)
      for (long dy = -1; dy <= 1; dy++)
        for (long dx = -1; dx <= 1; dx++) {
          const long cx = ix[0] + dx, cy = ix[1] + dy, cz = ix[2] + dz;
          if (cx < 0 || cy < 0 || cz < 0 || cx >= n[0] || cy >= n[1] || cz >= n[2]) continue;
          for (int j = head[(cz * n[1] + cy) * n[0] + cx]; j >= 0; j = next[j]) {
            if (j == i || tag[j] == tag[i]) continue;
            // two particles of one structural member are bonded neighbours, never in contact
            if (type[i] == type[j] && type[i] < static_cast<int>(member_type_.size()) && member_type_[type[i]]) continue;
            if (j < nlocal && j < i) continue;  // a local pair once
            const double d0 = x[j][0] - x[i][0], d1 = x[j][1] - x[i][1], d2 = x[j][2] - x[i][2];
            const double reach = radius[i] + radius[j] + margin;
            if (d0 * d0 + d1 * d1 + d2 * d2 >= reach * reach) continue;
            cand_.push_back(Candidate{i, j, bonds_ ? bonds_->bond_slot(i, tag[j]) : -1});
          }
        }
  }
}

/* ----------------------------------------------------------------------
   per-atom tables, sorted by partner tag
------------------------------------------------------------------------- */

double *FixTbbmContacts::find(int a, int partner) const {
  const int n = static_cast<int>(tab_[a][0]);
  for (int s = 0; s < n; s++) {
    double *rec = &tab_[a][1 + s * REC];
    const int t = static_cast<int>(rec[0]);
    if (t == partner) return rec;
    if (t > partner) break;
  }
  return NULL;
}

void FixTbbmContacts::store(int a, int partner, const double *props) {
  double *t = tab_[a];
  const int n = static_cast<int>(t[0]);
  int s = 0;
  while (s < n && static_cast<int>(t[1 + s * REC]) < partner) s++;
  if (s < n && static_cast<int>(t[1 + s * REC]) == partner) {
    memcpy(&t[1 + s * REC + 1], props, sizeof(double) * NP);
    return;
  }
  if (n >= maxc_) {
    char msg[256];
    snprintf(msg, sizeof msg, "Illegal fix tbbm/contacts command: max_contacts %d is too small: atom %d has more contacts",
             maxc_, atom->tag[a]);
    error->one(FLERR, msg);
  }
  memmove(&t[1 + (s + 1) * REC], &t[1 + s * REC], sizeof(double) * (n - s) * REC);
  t[1 + s * REC] = partner;
  memcpy(&t[1 + s * REC + 1], props, sizeof(double) * NP);
  t[0] = n + 1;
}

void FixTbbmContacts::erase(int a, int partner) {
  double *t = tab_[a];
  const int n = static_cast<int>(t[0]);
  for (int s = 0; s < n; s++) {
    if (static_cast<int>(t[1 + s * REC]) != partner) continue;
    memmove(&t[1 + s * REC], &t[1 + (s + 1) * REC], sizeof(double) * (n - s - 1) * REC);
    t[0] = n - 1;
    return;
  }
}

/* ----------------------------------------------------------------------
   one evaluation of every candidate pair; stepping: the step's increment, the tables updated;
   else (setup): the loads of the stored state (no increment), nothing changed
------------------------------------------------------------------------- */

void FixTbbmContacts::evaluate(bool stepping) {
  if (!valid_) build_candidates();
  const double dt = stepping ? update->dt : 0.0;
  double **x = atom->x, **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  const double *radius = atom->radius, *rmass = atom->rmass;
  const int *tag = atom->tag;
  const int nlocal = atom->nlocal;
  const size_t nc = cand_.size();
  res_.resize(nc);
  for (int k = 0; k < 4; k++) counts_[k] = 0.0;
  std::vector<unsigned char> had(nc, 0);
  // the reference's moduli (tbbm.reference.contacts), for the stored energy only; a pair of two
  // materials takes the core's E* and G*
  auto moduli = [](const HertzMindlinContact &law, double &es, double &gs) {
    if (law.mixed()) {
      es = law.effectiveYoung();
      gs = law.effectiveShear();
      return;
    }
    const double E = law.material().young, nu = law.material().poisson;
    es = 1.0 / (2.0 * (1.0 - nu * nu) / E);
    gs = 1.0 / (2.0 * 2.0 * (2.0 - nu) * (1.0 + nu) / E);
  };
  double estar, gstar;
  moduli(law_, estar, gstar);
  const int *type = atom->type;
  if (stepping) {
    scale_ = tbbm::UnbalancedForce();
    work_ = stored_ = 0.0;
  }

  for (size_t k = 0; k < nc; k++) {
    const Candidate &c = cand_[k];
    const int i = c.i, j = c.j;
    Result &r = res_[k];
    r.in_contact = 0;
    const bool counted_here = j < nlocal || tag[i] < tag[j];  // each pair once over all ranks
    const double d0 = x[j][0] - x[i][0], d1 = x[j][1] - x[i][1], d2 = x[j][2] - x[i][2];
    const double dsq = d0 * d0 + d1 * d1 + d2 * d2, rsum = radius[i] + radius[j];
    double overlap0 = 0.0;
    int kind = 0;
    if (c.bond_slot >= 0) {
      if (bonds_->bond_intact(i, c.bond_slot)) {  // the bond carries the pair alone
        if (counted_here && dsq < rsum * rsum) counts_[2] += 1.0;
        continue;
      }
      overlap0 = bonds_->bond_overlap0(i, c.bond_slot);
      kind = 1;
    }
    const double *rec = find(i, tag[j]);
    const double reach = rsum - overlap0;
    if (!rec && (reach <= 0 || dsq >= reach * reach)) continue;  // apart, no history to drop
    had[k] = rec != NULL;
    if (rec) memcpy(r.props, rec + 1, sizeof(double) * NP);
    else {
      for (int p = 0; p < NP; p++) r.props[p] = 0.0;
      r.props[HertzMindlinContact::kOverlap0] = overlap0;
    }
    tbbm::ElementData ei, ej;
    ei.id = tag[i];
    ej.id = tag[j];
    ei.radius = radius[i];
    ej.radius = radius[j];
    ei.mass = rmass[i];
    ej.mass = rmass[j];
    for (int q = 0; q < 3; q++) {
      ei.position[q] = x[i][q];
      ei.velocity[q] = v[i][q];
      ei.angular_velocity[q] = omega[i][q];
      ej.position[q] = x[j][q];
      ej.velocity[q] = v[j][q];
      ej.angular_velocity[q] = omega[j][q];
    }
    const HertzMindlinContact &law = law_of(type[i], type[j]);  // materials follow the atoms as passed
    const tbbm::HertzMindlinResult h = law.calculateForce(ei, ej, dt, r.props);
    r.in_contact = h.in_contact ? 1 : 0;
    r.kind = kind;
    r.sliding = h.sliding ? 1 : 0;
    r.overlap = h.overlap;
    r.normal_force = h.normal_force;
    if (!h.in_contact) continue;
    for (int q = 0; q < 3; q++) {
      r.load_i[q] = h.element1.force[q] + h.element1.dissipative_force[q];
      r.load_i[3 + q] = h.element1.torque[q] + h.element1.dissipative_torque[q];
      r.load_j[q] = h.element2.force[q] + h.element2.dissipative_force[q];
      r.load_j[3 + q] = h.element2.torque[q] + h.element2.dissipative_torque[q];
    }
    if (counted_here) {
      counts_[0] += 1.0;
      counts_[1] += kind;
      counts_[3] += r.sliding;
      if (stepping) {
        const double *lj = r.load_j, *li = r.load_i;
        scale_.addInteraction(std::sqrt(lj[0] * lj[0] + lj[1] * lj[1] + lj[2] * lj[2]));
        double power = 0.0;
        for (int q = 0; q < 3; q++)
          power += li[q] * v[i][q] + li[3 + q] * omega[i][q] + lj[q] * v[j][q] + lj[3 + q] * omega[j][q];
        work_ -= power * dt;
        // Hertz (8/15) E* sqrt(R*) delta^(5/2) and the tangential spring S_t |s|^2 / 2
        if (!laws_.empty()) moduli(law, estar, gstar);
        const double d = h.overlap, rstar = radius[i] * radius[j] / (radius[i] + radius[j]);
        const double st = 8.0 * gstar * std::sqrt(rstar * d);
        const double *sp = r.props + HertzMindlinContact::kShearDisplacement;
        stored_ += (8.0 / 15.0) * estar * std::sqrt(rstar) * d * d * std::sqrt(d) +
                   0.5 * st * (sp[0] * sp[0] + sp[1] * sp[1] + sp[2] * sp[2]);
        // and the rolling spring's |M_r|^2 / (2 k_r)
        const double kr = HertzMindlinContact::rollingStiffness(estar, rstar, d, law.rollingFriction());
        const double *mr = r.props + HertzMindlinContact::kRollingMoment;
        if (kr > 0) stored_ += (mr[0] * mr[0] + mr[1] * mr[1] + mr[2] * mr[2]) / (2.0 * kr);
      }
    }
  }

  // the tables: new contacts in, ended ones out, both ends of a local pair alike
  if (stepping)
    for (size_t k = 0; k < nc; k++) {
      const Candidate &c = cand_[k];
      const Result &r = res_[k];
      if (r.in_contact) {
        store(c.i, tag[c.j], r.props);
        if (c.j < nlocal) store(c.j, tag[c.i], r.props);
      } else if (had[k]) {
        erase(c.i, tag[c.j]);
        if (c.j < nlocal) erase(c.j, tag[c.i]);
      }
    }

  // loads on the local atoms, each atom's contacts in increasing partner tag
  share_start_.assign(static_cast<size_t>(nlocal) + 1, 0);
  for (size_t k = 0; k < nc; k++) {
    if (!res_[k].in_contact) continue;
    share_start_[cand_[k].i + 1]++;
    if (cand_[k].j < nlocal) share_start_[cand_[k].j + 1]++;
  }
  for (int i = 0; i < nlocal; i++) share_start_[i + 1] += share_start_[i];
  share_.resize(share_start_[nlocal]);
  std::vector<int> fill(share_start_.begin(), share_start_.end() - 1);
  for (size_t k = 0; k < nc; k++) {
    if (!res_[k].in_contact) continue;
    const Candidate &c = cand_[k];
    share_[fill[c.i]++] = Share{tag[c.j], static_cast<int>(k), 0};
    if (c.j < nlocal) share_[fill[c.j]++] = Share{tag[c.i], static_cast<int>(k), 1};
  }
  for (int i = 0; i < nlocal; i++) {
    Share *b = share_.data() + share_start_[i], *e = share_.data() + share_start_[i + 1];
    if (e - b > 1) std::sort(b, e, [](const Share &u, const Share &w) { return u.partner < w.partner; });
    double sum[3] = {0.0, 0.0, 0.0};
    for (Share *s = b; s != e; s++) {
      const double *l = s->side ? res_[s->k].load_j : res_[s->k].load_i;
      for (int q = 0; q < 3; q++) {
        f[i][q] += l[q];
        torque[i][q] += l[3 + q];
        sum[q] += l[q];
      }
    }
    for (int q = 0; q < 3; q++) cf_[i][q] = sum[q];
  }
  eval_step_ = update->ntimestep;

  // local array: each contact once (from the rank of the smaller tag when the pair crosses ranks)
  if (local_every_ > 0 && update->ntimestep % local_every_ == 0) {
    int rows = 0;
    for (size_t k = 0; k < nc; k++)
      if (res_[k].in_contact && (cand_[k].j < nlocal || tag[cand_[k].i] < tag[cand_[k].j])) rows++;
    if (rows > maxrows_) {
      maxrows_ = std::max(rows, 2 * maxrows_);
      memory->destroy(array_local);
      memory->create(array_local, maxrows_, NLOCALCOLS, "tbbm/contacts:array_local");
    }
    int m = 0;
    for (size_t k = 0; k < nc; k++) {
      const Candidate &c = cand_[k];
      const Result &r = res_[k];
      if (!r.in_contact || !(c.j < nlocal || tag[c.i] < tag[c.j])) continue;
      const bool i_first = tag[c.i] < tag[c.j];
      double *row = array_local[m++];
      row[0] = i_first ? tag[c.i] : tag[c.j];
      row[1] = i_first ? tag[c.j] : tag[c.i];
      const double *lb = i_first ? r.load_j : r.load_i;
      for (int q = 0; q < 3; q++) row[2 + q] = lb[q];
      row[5] = r.overlap;
      row[6] = r.normal_force;
      row[7] = r.kind;
    }
    nrows_ = rows;
    size_local_rows = rows;
  }
}

void FixTbbmContacts::setup_pre_force(int) { evaluate(false); }

void FixTbbmContacts::step_energy(double &work, double &stored) const {
  work = work_;
  stored = stored_;
}

void FixTbbmContacts::pre_force(int) {
  tbbm_timer::Scope timed(hook_seconds_);
  evaluate(true);
}

double FixTbbmContacts::compute_vector(int n) {
  // collective: every rank evaluates the same variables at the same step
  if (total_step_ != eval_step_) {
    MPI_Allreduce(counts_, totals_, 4, MPI_DOUBLE, MPI_SUM, world);
    total_step_ = eval_step_;
  }
  return (n >= 0 && n < 4) ? totals_[n] : 0.0;
}

/* ----------------------------------------------------------------------
   per-atom tables: grow, copy, exchange, restart
------------------------------------------------------------------------- */

void FixTbbmContacts::grow_arrays(int nmax) {
  memory->grow(tab_, nmax, width_, "tbbm/contacts:tab");
  memory->grow(cf_, nmax, 3, "tbbm/contacts:cf");
  array_atom = cf_;
}

void FixTbbmContacts::copy_arrays(int i, int j, int) {
  valid_ = 0;
  memcpy(tab_[j], tab_[i], sizeof(double) * (1 + static_cast<int>(tab_[i][0]) * REC));
  memcpy(cf_[j], cf_[i], sizeof(double) * 3);
}

void FixTbbmContacts::set_arrays(int i) {
  valid_ = 0;
  tab_[i][0] = 0.0;
  cf_[i][0] = cf_[i][1] = cf_[i][2] = 0.0;
}

int FixTbbmContacts::pack_exchange(int i, double *buf) {
  valid_ = 0;
  const int m = 1 + static_cast<int>(tab_[i][0]) * REC;
  memcpy(buf, tab_[i], sizeof(double) * m);
  return m;
}

int FixTbbmContacts::unpack_exchange(int nlocal, double *buf) {
  valid_ = 0;
  const int m = 1 + static_cast<int>(buf[0]) * REC;
  memcpy(tab_[nlocal], buf, sizeof(double) * m);
  return m;
}

int FixTbbmContacts::pack_restart(int i, double *buf) {
  const int m = 1 + static_cast<int>(tab_[i][0]) * REC;
  buf[0] = m + 1;
  memcpy(buf + 1, tab_[i], sizeof(double) * m);
  return m + 1;
}

void FixTbbmContacts::unpack_restart(int nlocal, int nth) {
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  const int n = static_cast<int>(extra[nlocal][m]);
  if (n > maxc_) error->one(FLERR, "Fix tbbm/contacts: restart holds more contacts per atom than max_contacts");
  valid_ = 0;
  memcpy(tab_[nlocal], &extra[nlocal][m], sizeof(double) * (1 + n * REC));
}

int FixTbbmContacts::size_restart(int i) { return 2 + static_cast<int>(tab_[i][0]) * REC; }

int FixTbbmContacts::maxsize_restart() { return 2 + maxc_ * REC; }

void FixTbbmContacts::write_restart(FILE *fp) {
  if (comm->me == 0) {
    double list[2] = {static_cast<double>(maxc_), static_cast<double>(REC)};
    int size = sizeof(list);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), 2, fp);
  }
}

void FixTbbmContacts::restart(char *buf) {
  const double *list = reinterpret_cast<const double *>(buf);
  const int rec = static_cast<int>(list[1]);
  if (rec == 1 + HertzMindlinContact::kPropertySizeBeforeRolling)
    error->all(FLERR, "Fix tbbm/contacts: restart file written before the contacts' rolling moment (contact records of "
                      "5 values, this build's are 8): its contacts cannot be continued; start from the data file");
  if (rec != REC) {
    const std::string msg = "Fix tbbm/contacts: restart file written with another contact record layout (" +
                            std::to_string(rec) + " values per contact, this build's are " + std::to_string(REC) + ")";
    error->all(FLERR, msg.c_str());
  }
  if (static_cast<int>(list[0]) > maxc_)
    illegal("max_contacts " + std::to_string(maxc_) + " is smaller than the restart file's " +
            std::to_string(static_cast<int>(list[0])));
}

double FixTbbmContacts::memory_usage() {
  return static_cast<double>(atom->nmax) * (width_ + 3) * sizeof(double) +
         static_cast<double>(maxrows_) * NLOCALCOLS * sizeof(double) +
         static_cast<double>(cand_.capacity()) * sizeof(Candidate) + static_cast<double>(res_.capacity()) * sizeof(Result) +
         static_cast<double>(share_.capacity()) * sizeof(Share) + static_cast<double>(share_start_.capacity()) * sizeof(int);
}
