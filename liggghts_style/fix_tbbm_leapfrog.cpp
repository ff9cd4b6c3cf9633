/* fix tbbm/leapfrog: see fix_tbbm_leapfrog.h and doc/fix_tbbm_leapfrog.md. */

#include "fix_tbbm_leapfrog.h"
#include "tbbm_parse.h"
#include "tbbm_rows.h"
#include "tbbm_timer.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_bond_timoshenko.h"
#include "fix_tbbm_contacts.h"
#include "fix_tbbm_load.h"
#include "fix_tbbm_plane.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {

using tbbm_parse::to_int;
using tbbm_parse::to_number;
}  // namespace

FixTbbmLeapfrog::FixTbbmLeapfrog(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), alpha_(0.0), damping_until_(INFINITY), tolerance_(0.0), every_(100), stop_every_(0),
      steps_(-1), bonds_(NULL), moment_length_(0.0), pa_(NULL), started_(0), restarted_(0), halted_(0), unbalanced_(NAN),
      contact_energy_(0.0), plane_stored_(0.0), work_ahead_(0.0), dissipated_ahead_(0.0), kinetic_(0.0), unbalanced_step_(-1), row_step_(-1), dt0_(0.0), ts_(NULL) {
  gravity_[0] = gravity_[1] = gravity_[2] = 0.0;
  parse(narg, arg);
  time_integrate = 1;
  restart_global = 1;
  restart_peratom = 1;
  vector_flag = 1;
  size_vector = 4;
  global_freq = 1;
  extvector = 0;
  comm->maxexchange_fix += PA;
  // the per-atom record as an array (dump custom f_ID[k]): orientation, load before damping
  peratom_flag = 1;
  size_peratom_cols = PA;
  peratom_freq = 1;
  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
  read_particles();
}

FixTbbmLeapfrog::~FixTbbmLeapfrog() {
  atom->delete_callback(id, 0);
  atom->delete_callback(id, 1);
  memory->destroy(pa_);
  if (ts_) fclose(ts_);
}

int FixTbbmLeapfrog::setmask() {
  return FINAL_INTEGRATE;
}

void FixTbbmLeapfrog::illegal(const std::string &what) {
  std::string msg = "Illegal fix tbbm/leapfrog command: " + what;
  error->all(FLERR, msg.c_str());
  throw std::runtime_error(msg);
}

void FixTbbmLeapfrog::parse(int narg, char **arg) {
  int iarg = 3;
  while (iarg < narg) {
    std::string k(arg[iarg]);
    auto need = [&](int n) {
      if (iarg + n >= narg) illegal(k + " needs " + std::to_string(n) + " value" + (n > 1 ? "s" : ""));
    };
    auto num = [&](const char *text, bool inf) {
      double v;
      if (!to_number(text, v, inf)) illegal(k + " " + text + " is not a number");
      return v;
    };
    if (k == "particles") { need(1); particles_file_ = arg[iarg + 1]; iarg += 2; }
    else if (k == "damping") {
      need(1); alpha_ = num(arg[iarg + 1], false);
      if (alpha_ < 0 || alpha_ >= 1) illegal("damping " + std::string(arg[iarg + 1]) + " must be in [0, 1)");
      iarg += 2;
    } else if (k == "damping_until") {
      need(1); damping_until_ = num(arg[iarg + 1], true);
      if (damping_until_ < 0) illegal("damping_until must be >= 0");
      iarg += 2;
    } else if (k == "gravity") {
      need(3);
      for (int c = 0; c < 3; c++) gravity_[c] = num(arg[iarg + 1 + c], false);
      iarg += 4;
    } else if (k == "bonds") { need(1); bonds_id_ = arg[iarg + 1]; iarg += 2; }
    else if (k == "every") {
      need(1); long long n;
      if (!to_int(arg[iarg + 1], n) || n < 1) illegal("every " + std::string(arg[iarg + 1]) + " must be >= 1");
      every_ = static_cast<int>(n); iarg += 2;
    } else if (k == "stop_every") {
      need(1); long long n;
      if (!to_int(arg[iarg + 1], n) || n < 1 || n > 2000000000)
        illegal("stop_every " + std::string(arg[iarg + 1]) + " must be >= 1");
      stop_every_ = static_cast<int>(n); iarg += 2;
    } else if (k == "steps") {
      need(1); long long n;
      if (!to_int(arg[iarg + 1], n) || n < 0) illegal("steps " + std::string(arg[iarg + 1]) + " must be >= 0");
      steps_ = n; iarg += 2;
    } else if (k == "static_tolerance") {
      need(1); tolerance_ = num(arg[iarg + 1], false);
      if (tolerance_ < 0) illegal("static_tolerance must be >= 0");
      iarg += 2;
    } else if (k == "moment_length") {
      need(1); moment_length_ = num(arg[iarg + 1], false);
      if (!(moment_length_ > 0)) illegal("moment_length " + std::string(arg[iarg + 1]) + " must be > 0 (m)");
      iarg += 2;
    } else if (k == "timeseries") { need(1); timeseries_file_ = arg[iarg + 1]; iarg += 2; }
    else if (k == "track") {
      need(1); long long n;
      if (!to_int(arg[iarg + 1], n) || n < 0) illegal("track needs a count");
      need(1 + static_cast<int>(n));
      for (int j = 0; j < n; j++) {
        long long t;
        if (!to_int(arg[iarg + 2 + j], t) || t < 1) illegal("track " + std::string(arg[iarg + 2 + j]) + " is not an atom ID");
        track_.push_back(static_cast<int>(t));
      }
      iarg += 2 + static_cast<int>(n);
    } else illegal("unknown keyword " + k);
  }
}

// particles file: tag mass inertia bx by bz bX bY bZ fx fy fz mx my mz load_until
void FixTbbmLeapfrog::read_particles() {
  if (particles_file_.empty()) return;
  std::string bad;
  const std::vector<double> flat = tbbm_rows::broadcast(particles_file_, world,
      [](const std::vector<std::string> &w, std::vector<double> &out) -> std::string {
        if (w.size() != 16) return "expected 16 values";
        for (int c = 0; c < 16; c++) {
          double v;
          if (!to_number(w[c].c_str(), v, c == 15)) return w[c] + " is not a number";
          out.push_back(v);
        }
        return "";
      }, bad);
  if (!bad.empty()) illegal("particles " + bad);
  const int n = static_cast<int>(flat.size());
  for (int r = 0; r < n; r += 16) {
    const double *w = &flat[r];
    int i = atom->map(static_cast<int>(w[0]));
    if (i < 0 || i >= atom->nlocal) continue;
    double *p = pa_[i];
    p[MASS] = w[1];
    p[INERTIA] = w[2];
    int bits = 0;
    for (int c = 0; c < 6; c++) if (w[3 + c] != 0.0) bits |= 1 << c;
    p[BLOCKED] = bits;
    for (int c = 0; c < 3; c++) { p[FEXT + c] = w[9 + c]; p[MEXT + c] = w[12 + c]; }
    p[LOAD_UNTIL] = w[15];
    atom->rmass[i] = w[1];
  }
}

void FixTbbmLeapfrog::init() {
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix tbbm/leapfrog requires atom_style sphere");
  bonds_ = NULL;
  if (!bonds_id_.empty()) {
    int ifix = modify->find_fix(bonds_id_.c_str());
    if (ifix < 0 || strcmp(modify->fix[ifix]->style, "bond/timoshenko") != 0)
      illegal("bonds " + bonds_id_ + " is not the ID of a fix bond/timoshenko");
    bonds_ = static_cast<FixBondTimoshenko *>(modify->fix[ifix]);
  }
  planes_.clear();
  contacts_.clear();
  loads_.clear();
  for (int k = 0; k < modify->nfix; k++) {
    if (strcmp(modify->fix[k]->style, "tbbm/load") == 0) loads_.push_back(static_cast<FixTbbmLoad *>(modify->fix[k]));
    if (strcmp(modify->fix[k]->style, "tbbm/plane") == 0) planes_.push_back(static_cast<FixTbbmPlane *>(modify->fix[k]));
    if (strcmp(modify->fix[k]->style, "tbbm/contacts") == 0)
      contacts_.push_back(static_cast<FixTbbmContacts *>(modify->fix[k]));
  }
  for (int i = 0; i < atom->nlocal; i++)
    if (pa_[i][MASS] <= 0.0) {  // not in the particles file: sphere defaults
      pa_[i][MASS] = atom->rmass[i];
      pa_[i][INERTIA] = 0.4 * atom->rmass[i] * atom->radius[i] * atom->radius[i];
    }
}

void FixTbbmLeapfrog::setup(int) {
  // times are step x dt (as in the reference): the step must stay what it was at the start
  if (dt0_ == 0.0) dt0_ = update->dt;
  else if (update->dt != dt0_)
    error->all(FLERR, "Fix tbbm/leapfrog: the timestep changed since the first run (times are step x dt)");
  if (!timeseries_file_.empty() && ts_ == NULL && comm->me == 0) {
    ts_ = fopen(timeseries_file_.c_str(), restarted_ || started_ ? "a" : "w");
    if (!ts_) error->one(FLERR, ("Fix tbbm/leapfrog: cannot open " + timeseries_file_).c_str());
    if (!restarted_ && !started_) {
      fprintf(ts_, "step,time,kinetic_energy,bond_energy,contact_energy,dissipated_energy,external_work,"
                   "broken_bonds,unbalanced_force");
      for (int t : track_) fprintf(ts_, ",x_%d,y_%d,z_%d", t - 1, t - 1, t - 1);
      fputc('\n', ts_);
    }
  }
  if (!started_ && !restarted_) {
    unbalanced_ = NAN;
    row(true);
  }
  started_ = 1;
}

void FixTbbmLeapfrog::post_run() {
  if (ts_) fflush(ts_);
}

/* ----------------------------------------------------------------------
   section 4: the core's harness (tbbm/harness.hpp) steps each particle (damping, blocked
   components, gravity after damping, v then x, then q) and keeps the energy and force sums
------------------------------------------------------------------------- */

void FixTbbmLeapfrog::final_integrate() {
  if (halted_) return;  // a static or diverged run does not move any more
  tbbm_timer::Scope timed(hook_seconds_);
  const double dt = update->dt;
  const double t = (update->ntimestep - 1) * dt;  // constant dt (checked by tbbm/leapfrog)
  const double alpha = tbbm::dampingAt(alpha_, t, damping_until_);
  double **x = atom->x, **v = atom->v, **w = atom->omega, **f = atom->f, **tq = atom->torque;
  const int nlocal = atom->nlocal;
  tbbm::StepPower power;          // this rank, this step
  tbbm::UnbalancedForce particles;  // this rank: the net forces of the movable particles
  tbbm::UnbalancedForce loads;      // this rank: |f_ext| of the loaded particles (a force scale)
  tbbm::UnbalancedLoad structure;   // this rank, with moment_length: net forces and moments of the movable particles
  double ext_moments = 0.0;         // this rank, with moment_length: |m_ext| of every particle (a moment scale)
  for (FixTbbmLoad *l : loads_) l->evaluate(t);  // positions of step n, on every rank alike
  for (int i = 0; i < nlocal; i++) {
    if (!(atom->mask[i] & groupbit)) continue;
    double *p = pa_[i];
    const bool loaded = t < p[LOAD_UNTIL];
    const int bits = static_cast<int>(p[BLOCKED]);
    double F[3], M[3], Fe[3], Me[3];
    bool any_ext = false;
    double Fs[3] = {0.0, 0.0, 0.0}, Ms[3] = {0.0, 0.0, 0.0};
    for (FixTbbmLoad *l : loads_) l->add_to(i, Fs, Ms);  // in deck order, as the reference sums its [[loads]]
    for (int c = 0; c < 3; c++) {
      Fe[c] = loaded ? p[FEXT + c] : 0.0;
      Me[c] = loaded ? p[MEXT + c] : 0.0;
      if (!loads_.empty()) {
        Fe[c] += Fs[c];
        Me[c] += Ms[c];
      }
      if (Fe[c] != 0.0) any_ext = true;
      F[c] = f[i][c] + Fe[c];
      M[c] = tq[i][c] + Me[c];
      p[FORCE + c] = F[c];
      p[MOMENT + c] = M[c];
    }
    if (any_ext) loads.addInteraction(std::sqrt(Fe[0] * Fe[0] + Fe[1] * Fe[1] + Fe[2] * Fe[2]));
    particles.addParticle(F, p[MASS], gravity_, bits);
    if (moment_length_ > 0) {
      structure.addParticle(F, M, p[MASS], gravity_, bits, moment_length_);
      ext_moments += std::sqrt(Me[0] * Me[0] + Me[1] * Me[1] + Me[2] * Me[2]);
    }
    tbbm::leapfrogSphere(x[i], v[i], w[i], p + Q, F, M, Fe, Me, p[MASS], p[INERTIA], bits, gravity_, alpha, dt, power);
  }
  // the planes' and the contacts' energies of this step (the reference's bookkeeping): the walls' push on
  // their prescribed paths is external work; what went into a contact and is not stored now was dissipated
  double loc[10] = {power.work, power.dissipated, 0.0, 0.0, 0.0, 0.0, 0.0, power.work_ahead, power.dissipated_ahead,
                    power.kinetic}, glob[10];
  for (FixTbbmPlane *p : planes_) {
    double pw, pin, pst, pwa, pina;
    p->step_energy(pw, pin, pst, pwa, pina);
    loc[2] += pw;
    loc[3] += pin;
    loc[4] += pst;
    loc[7] += pwa;
    loc[8] += pina;
  }
  for (FixTbbmContacts *c : contacts_) {
    double cw, cst;
    c->step_energy(cw, cst);
    loc[5] += cw;
    loc[6] += cst;
  }
  // the particle contacts' power is on v(n-1/2): it already ends at the instant of the forces
  MPI_Allreduce(loc, glob, 10, MPI_DOUBLE, MPI_SUM, world);
  work_ahead_ = glob[7];
  dissipated_ahead_ = glob[8];
  kinetic_ = glob[9];
  balance_.addStep(glob[0] + glob[2], glob[1] + tbbm::EnergyBalance::storeLoss(glob[3], glob[4], plane_stored_) +
                                          tbbm::EnergyBalance::storeLoss(glob[5], glob[6], contact_energy_));
  plane_stored_ = glob[4];
  contact_energy_ = glob[6];
  if (bonds_) {
    double rel = bonds_->released_energy(), relsum;
    MPI_Allreduce(&rel, &relsum, 1, MPI_DOUBLE, MPI_SUM, world);
    balance_.dissipated += relsum;  // the strain energy of the bonds broken this step
  }
  const bigint step = update->ntimestep;
  const bool row_step = step % every_ == 0 || step == steps_;
  if (row_step || (stop_every_ > 0 && step % stop_every_ == 0)) {
    // interaction force scale: bonds, contacts, planes, external loads (the reference's order)
    tbbm::UnbalancedForce scale;
    if (bonds_) scale.add(bonds_->step_scale());
    for (FixTbbmContacts *c : contacts_) scale.add(c->step_scale());
    for (FixTbbmPlane *p : planes_) scale.add(p->step_scale());
    scale.add(loads);
    particles.add(scale);
    // the force ratio's sums, then the structures' (with moment_length: moments over that length)
    const double bond_moments = bonds_ && moment_length_ > 0 ? bonds_->step_moment_scale() : 0.0;
    double l[7] = {particles.residual_sum, particles.movable, particles.scale_sum, particles.scale_count,
                   structure.residual_sum, structure.movable, bond_moments + ext_moments}, g[7];
    MPI_Allreduce(l, g, 7, MPI_DOUBLE, MPI_SUM, world);
    if (moment_length_ > 0) {
      tbbm::UnbalancedLoad all;
      all.residual_sum = g[4];
      all.movable = g[5];
      all.scale_sum = g[2];
      all.moment_scale_sum = g[6];
      all.scale_count = g[3];
      unbalanced_ = all.ratio(moment_length_);
    } else {
      tbbm::UnbalancedForce all;
      all.residual_sum = g[0];
      all.movable = g[1];
      all.scale_sum = g[2];
      all.scale_count = g[3];
      unbalanced_ = all.ratio();
    }
    unbalanced_step_ = step;
  }
  if (row_step) {
    row(false);
    if (halted_ == 0 && tolerance_ > 0 && unbalanced_ < tolerance_) halted_ = 1;
  }
}

void FixTbbmLeapfrog::row(bool first) {
  double ke_loc = 0.0;
  for (int i = 0; first && i < atom->nlocal; i++) {  // row 0: the given velocities; then the last step's
    if (!(atom->mask[i] & groupbit)) continue;
    ke_loc += tbbm::kineticEnergy(pa_[i][MASS], pa_[i][INERTIA], atom->v[i], atom->omega[i]);
  }
  const int nt = static_cast<int>(track_.size());
  std::vector<double> loc(1 + 3 * nt, 0.0), glob(1 + 3 * nt, 0.0);
  loc[0] = ke_loc;
  for (int k = 0; k < nt; k++) {
    int i = atom->map(track_[k]);
    if (i >= 0 && i < atom->nlocal)
      for (int c = 0; c < 3; c++) loc[1 + 3 * k + c] = atom->x[i][c];
  }
  MPI_Allreduce(loc.data(), glob.data(), 1 + 3 * nt, MPI_DOUBLE, MPI_SUM, world);
  const double kinetic = first ? glob[0] : kinetic_;  // the sum of halves is half the sum, exactly
  const double benergy = bonds_ ? bonds_->energy_total() : 0.0;
  const int broken = bonds_ ? bonds_->broken_total() : 0;
  const bigint step = update->ntimestep;
  const double time = step * update->dt;
  const double stored = contact_energy_ + plane_stored_;  // particle and platen contacts, as the reference
  const double dissipated = balance_.dissipated - dissipated_ahead_, work = balance_.external_work - work_ahead_;
  const double vals[7] = {time, kinetic, benergy, stored, dissipated, work, static_cast<double>(broken)};
  for (int c = 0; c < 7; c++)
    if (!std::isfinite(vals[c])) halted_ = 2;
  if (halted_ == 2) return;  // non-finite: the run is reported as diverged, the row is not written
  row_step_ = step;
  if (ts_) {
    fprintf(ts_, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,", static_cast<long long>(step), time, kinetic, benergy,
            stored, dissipated, work, broken);
    if (std::isnan(unbalanced_)) fprintf(ts_, "nan"); else fprintf(ts_, "%.17g", unbalanced_);
    for (int k = 0; k < nt; k++)
      for (int c = 0; c < 3; c++) fprintf(ts_, ",%.17g", glob[1 + 3 * k + c]);
    fputc('\n', ts_);
    fflush(ts_);
  }
}

double FixTbbmLeapfrog::compute_vector(int n) {
  switch (n) {
    case 0: return halted_;
    case 1: return balance_.dissipated - dissipated_ahead_;  // at the rows' instant
    case 2: return balance_.external_work - work_ahead_;
    case 3: return unbalanced_;
  }
  return 0.0;
}

// timing file: the wall seconds of each tbbm fix's per-step hook so far, the largest and the mean over the
// ranks (fix tbbm/load is evaluated inside this fix's hook); collective
void FixTbbmLeapfrog::write_timing(const char *path) {
  std::vector<std::string> names;
  std::vector<double> mine;
  if (bonds_) { names.push_back(std::string(bonds_->id) + " bond/timoshenko"); mine.push_back(bonds_->hook_seconds()); }
  for (FixTbbmContacts *c : contacts_) { names.push_back(std::string(c->id) + " tbbm/contacts"); mine.push_back(c->hook_seconds()); }
  for (FixTbbmPlane *p : planes_) { names.push_back(std::string(p->id) + " tbbm/plane"); mine.push_back(p->hook_seconds()); }
  names.push_back(std::string(id) + " tbbm/leapfrog");
  mine.push_back(hook_seconds_);
  const int n = static_cast<int>(mine.size());
  std::vector<double> most(n), sum(n);
  MPI_Allreduce(mine.data(), most.data(), n, MPI_DOUBLE, MPI_MAX, world);
  MPI_Allreduce(mine.data(), sum.data(), n, MPI_DOUBLE, MPI_SUM, world);
  int ok = 1;
  if (comm->me == 0) {
    FILE *fp = fopen(path, "w");
    if (!fp) ok = 0;
    else {
      fprintf(fp, "# fix style seconds_max seconds_mean (wall seconds in the per-step hook, over %d ranks, to step %lld)\n",
              comm->nprocs, static_cast<long long>(update->ntimestep));
      for (int k = 0; k < n; k++) fprintf(fp, "%s %.9g %.9g\n", names[k].c_str(), most[k], sum[k] / comm->nprocs);
      fclose(fp);
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, (std::string("Fix tbbm/leapfrog: cannot write ") + path).c_str());
}

// state file: one line per atom, sorted by tag; collective
void FixTbbmLeapfrog::write_state(const char *path) {
  const int W = 23;
  std::vector<double> mine;
  for (int i = 0; i < atom->nlocal; i++) {
    mine.push_back(atom->tag[i]);
    for (int c = 0; c < 3; c++) mine.push_back(atom->x[i][c]);
    for (int c = 0; c < 3; c++) mine.push_back(atom->v[i][c]);
    for (int c = 0; c < 3; c++) mine.push_back(atom->omega[i][c]);
    for (int c = 0; c < 4; c++) mine.push_back(pa_[i][Q + c]);
    for (int c = 0; c < 3; c++) mine.push_back(pa_[i][FORCE + c]);
    for (int c = 0; c < 3; c++) mine.push_back(pa_[i][MOMENT + c]);
    double contact[3] = {0.0, 0.0, 0.0};  // the particle contacts' part of the force (every fix tbbm/contacts)
    for (FixTbbmContacts *fc : contacts_)
      for (int c = 0; c < 3; c++) contact[c] += fc->contact_force(i)[c];
    for (int c = 0; c < 3; c++) mine.push_back(contact[c]);
  }
  int n = static_cast<int>(mine.size());
  if (mine.empty()) mine.push_back(0.0);
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, world);
  int total = 0;
  if (comm->me == 0) for (int p = 0; p < comm->nprocs; p++) { displs[p] = total; total += counts[p]; }
  std::vector<double> all(total > 0 ? total : 1);
  MPI_Gatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0, world);
  int ok = 1;
  if (comm->me == 0) {
    int rows = total / W;
    std::vector<int> order(rows);
    for (int r = 0; r < rows; r++) order[r] = r;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return all[a * W] < all[b * W]; });
    FILE *fp = fopen(path, "w");
    if (!fp) ok = 0;
    else {
      const char *status = halted_ == 1 ? "static" : (halted_ == 2 ? "diverged" : "completed");
      fprintf(fp, "# step %lld time %.17g status %s dissipated %.17g external_work %.17g unbalanced %.17g atoms %d\n",
              static_cast<long long>(update->ntimestep), update->ntimestep * update->dt, status,
              balance_.dissipated - dissipated_ahead_, balance_.external_work - work_ahead_, unbalanced_, rows);
      fprintf(fp, "# tag x y z vx vy vz wx wy wz qw qx qy qz fx fy fz mx my mz cx cy cz\n");
      for (int r : order) {
        const double *row = &all[r * W];
        fprintf(fp, "%d", static_cast<int>(row[0]));
        for (int c = 1; c < W; c++) fprintf(fp, " %.17g", row[c]);
        fputc('\n', fp);
      }
      fclose(fp);
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, (std::string("Fix tbbm/leapfrog: cannot write ") + path).c_str());
}

int FixTbbmLeapfrog::modify_param(int narg, char **arg) {
  if (strcmp(arg[0], "write") == 0) {
    if (narg < 2) error->all(FLERR, "Illegal fix_modify command: write needs a file name");
    write_state(arg[1]);
    return 2;
  }
  if (strcmp(arg[0], "timing") == 0) {
    if (narg < 2) error->all(FLERR, "Illegal fix_modify command: timing needs a file name");
    write_timing(arg[1]);
    return 2;
  }
  if (strcmp(arg[0], "row") == 0) {
    // the row of the step where a deck ended the run (a [stop] rule), unless that step has one
    const bigint step = update->ntimestep;
    if (step != row_step_ && halted_ != 2) {
      if (unbalanced_step_ != step) unbalanced_ = NAN;  // not a stop_every step: no force scale kept
      row(false);
    }
    return 1;
  }
  return 0;
}

/* ---------------------------------------------------------------------- */

void FixTbbmLeapfrog::grow_arrays(int nmax) {
  memory->grow(pa_, nmax, PA, "tbbm/leapfrog:pa");
  array_atom = pa_;
}

void FixTbbmLeapfrog::copy_arrays(int i, int j, int) { memcpy(pa_[j], pa_[i], sizeof(double) * PA); }

void FixTbbmLeapfrog::set_arrays(int i) {
  double *p = pa_[i];
  for (int c = 0; c < PA; c++) p[c] = 0.0;
  p[Q] = 1.0;
  p[LOAD_UNTIL] = INFINITY;
  p[MASS] = 0.0;  // filled from rmass in init() unless the particles file gives it
}

int FixTbbmLeapfrog::pack_exchange(int i, double *buf) { memcpy(buf, pa_[i], sizeof(double) * PA); return PA; }

int FixTbbmLeapfrog::unpack_exchange(int nlocal, double *buf) { memcpy(pa_[nlocal], buf, sizeof(double) * PA); return PA; }

int FixTbbmLeapfrog::pack_restart(int i, double *buf) {
  buf[0] = PA + 1;
  memcpy(buf + 1, pa_[i], sizeof(double) * PA);
  return PA + 1;
}

void FixTbbmLeapfrog::unpack_restart(int nlocal, int nth) {
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  memcpy(pa_[nlocal], &extra[nlocal][m], sizeof(double) * PA);
}

int FixTbbmLeapfrog::size_restart(int) { return PA + 1; }

int FixTbbmLeapfrog::maxsize_restart() { return PA + 1; }

void FixTbbmLeapfrog::write_restart(FILE *fp) {
  if (comm->me == 0) {
    // the last step's ahead parts and kinetic energy too: a row written right after a restart needs them
    double list[11] = {static_cast<double>(started_), static_cast<double>(halted_), balance_.dissipated,
                       balance_.external_work, unbalanced_, dt0_, contact_energy_, plane_stored_, work_ahead_,
                       dissipated_ahead_, kinetic_};
    int size = sizeof(list);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), 11, fp);
  }
}

void FixTbbmLeapfrog::restart(char *buf) {
  const double *list = reinterpret_cast<const double *>(buf);
  started_ = static_cast<int>(list[0]);
  halted_ = static_cast<int>(list[1]);
  balance_.dissipated = list[2];
  balance_.external_work = list[3];
  unbalanced_ = list[4];
  dt0_ = list[5];
  contact_energy_ = list[6];
  plane_stored_ = list[7];
  work_ahead_ = list[8];
  dissipated_ahead_ = list[9];
  kinetic_ = list[10];
  restarted_ = 1;
}
