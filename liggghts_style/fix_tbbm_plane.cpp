/* fix tbbm/plane: see fix_tbbm_plane.h and doc/fix_tbbm_plane.md.

   Each rank computes the contacts of its own atoms with the plane (no ghosts involved); the
   per-atom contact state travels with the atoms (exchange, restart). Timing as in YADE, whose
   NewtonIntegrator moves a wall after the forces of the step: step n evaluates the plane where it
   is after n - 1 steps (moving with the velocity of the last move), then (force-driven) updates its
   velocity from the step's push summed over the processors, gives that velocity to the carried
   atoms (before fix tbbm/leapfrog moves them) and moves the plane by velocity x dt.

   Candidate list: atom i (centre x, radius r) touches the plane (point p, unit normal n) when
   r - (x - p) . n > 0, i.e. when its gap g = (x - p) . n - r is below 0. A rebuild lists the local
   atoms of the group with g < skin (and those with a contact state left, which the core resets).
   Since then g changed by dx . n - dp . n >= -|dx| - dp . n, so an atom left out cannot touch while
       D + (p - p_rebuild) . n < skin - margin,
   D a bound on the displacement of every local atom since the rebuild: half the neighbor skin
   when LIGGGHTS checks every step that no atom moved more than that since its last neighbor
   build (neigh_modify every 1 delay 0 check yes) and the list was made at that build (twice that
   when made later), else max(-(x - x_rebuild) . n) over the local atoms, measured each step.
   Local indices change only at a neighbor build (exchange, sorting): the list is rebuilt then. */

#include "fix_tbbm_plane.h"
#include "tbbm_timer.h"
#include "tbbm_parse.h"
#include "tbbm/structural_loads.hpp"

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "memory.h"
#include "neighbor.h"
#include "update.h"

using namespace LAMMPS_NS;
using namespace FixConst;

namespace {

using tbbm_parse::to_int;
using tbbm_parse::to_number;

const int NVEC = 11;  // force on the plane (3), contacts, point of the evaluation (3), point now (3), list rebuilds

// global restart data: a NaN first (a point never is: the files before the speed held the point only),
// this layout's number, point (3), velocity (3), speed
const double RESTART_LAYOUT = 2.0;
const int RESTART_SIZE = 9;


// keyword of this fix for a key of the core's ParameterError ("plane.plane_young" -> young)
std::string keyword_of(const std::string &key) {
  std::string k = key.compare(0, 6, "plane.") == 0 ? key.substr(6) : key;
  if (k == "plane_young") return "young";
  if (k == "plane_poisson") return "poisson";
  return k;
}

}  // namespace

FixTbbmPlane::FixTbbmPlane(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), driven_(false), force_(0.0), mass_(NAN), force_until_(INFINITY), force_ramp_(0.0), alpha_(0.0),
      damping_until_(INFINITY), speed_(0.0), carrybit_(0), axis_(-1), state_(NULL), eval_step_(-1),
      total_step_(-2), stored_(0.0), estar_(0.0), shear_coef_(0.0), every_(0), fp_(NULL), row_step_(-1), restarted_(0), skin_arg_(-1.0), skin_(0.0),
      margin_(0.0), listed_(false), at_build_(false), measured_(false), ncalls_(-1), nlocal_(-1), rebuilds_(0) {
  for (int c = 0; c < 3; c++)
    point_[c] = normal_[c] = velocity_[c] = prescribed_[c] = eval_point_[c] = ref_point_[c] = 0.0;
  for (int c = 0; c < 5; c++) local_[c] = total_[c] = 0.0;
  material_.particle_young = material_.particle_poisson = NAN;
  material_.plane_young = material_.plane_poisson = material_.friction = NAN;
  material_.restitution = 1.0;
  parse(narg, arg);
  try {
    law_.setup(material_);
  } catch (const tbbm::ParameterError &e) {
    illegal(keyword_of(e.key()) + " " + e.value() + " (" + e.what() + ")");
  }
  for (int c = 0; c < 3; c++) eval_point_[c] = point_[c];
  {  // the core's moduli (tbbm::PlaneContact::setup), for the stored energy only
    const tbbm::PlaneMaterial &m = material_;
    estar_ = 1.0 / ((1.0 - m.particle_poisson * m.particle_poisson) / m.particle_young +
                    (1.0 - m.plane_poisson * m.plane_poisson) / m.plane_young);
    const double G = 0.5 * (m.particle_young / (2.0 * (1.0 + m.particle_poisson)) +
                            m.plane_young / (2.0 * (1.0 + m.plane_poisson)));
    shear_coef_ = 4.0 * G / (2.0 - 0.5 * (m.particle_poisson + m.plane_poisson));
  }

  restart_global = 1;
  restart_peratom = 1;
  vector_flag = 1;
  size_vector = NVEC;
  global_freq = 1;
  extvector = -1;
  extlist = new int[NVEC]{1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0};
  comm->maxexchange_fix += NS;
  grow_arrays(atom->nmax);
  atom->add_callback(0);
  atom->add_callback(1);
  for (int i = 0; i < atom->nlocal; i++) set_arrays(i);
}

FixTbbmPlane::~FixTbbmPlane() {
  atom->delete_callback(id, 0);
  atom->delete_callback(id, 1);
  memory->destroy(state_);
  delete[] extlist;
  if (fp_) fclose(fp_);
  law_.stopping();
}

int FixTbbmPlane::setmask() { return POST_FORCE | (every_ > 0 ? END_OF_STEP : 0); }

void FixTbbmPlane::illegal(const std::string &what) {
  std::string msg = "Illegal fix tbbm/plane command: " + what;
  error->all(FLERR, msg.c_str());
  throw std::runtime_error(msg);  // not reached: error->all exits
}

void FixTbbmPlane::parse(int narg, char **arg) {
  bool have_point = false, have_normal = false;
  std::vector<std::string> motion;  // the keywords of a force-driven plane given (they need force)
  int iarg = 3;
  while (iarg < narg) {
    const std::string k(arg[iarg]);
    auto need = [&](int n) {
      if (iarg + n >= narg) illegal(k + " needs " + std::to_string(n) + " value" + (n > 1 ? "s" : ""));
    };
    auto num = [&](int at) {
      double v;
      if (!to_number(arg[at], v)) illegal(k + " " + arg[at] + " is not a finite number");
      return v;
    };
    if (k == "point" || k == "normal" || k == "velocity") {
      need(3);
      double *dst = k == "point" ? point_ : (k == "normal" ? normal_ : prescribed_);
      for (int c = 0; c < 3; c++) dst[c] = num(iarg + 1 + c);
      if (k == "point") have_point = true;
      if (k == "normal") have_normal = true;
      iarg += 4;
    } else if (k == "young" || k == "poisson" || k == "particle_young" || k == "particle_poisson" ||
               k == "friction" || k == "restitution") {
      need(1);
      const double v = num(iarg + 1);
      if (k == "young") material_.plane_young = v;
      else if (k == "poisson") material_.plane_poisson = v;
      else if (k == "particle_young") material_.particle_young = v;
      else if (k == "particle_poisson") material_.particle_poisson = v;
      else if (k == "friction") material_.friction = v;
      else material_.restitution = v;
      iarg += 2;
    } else if (k == "force" || k == "mass" || k == "force_until" || k == "force_ramp" || k == "damping" ||
               k == "damping_until") {
      need(1);
      const std::string text(arg[iarg + 1]);
      const bool inf = k == "force_until" || k == "damping_until";  // inf: never switched off
      double v;
      if (!to_number(arg[iarg + 1], v, inf))
        illegal(k + " " + text + (inf ? " is not a number" : " is not a finite number"));
      if (k == "force") {
        if (!(v >= 0)) illegal("force " + text + " must be >= 0 (N)");
        force_ = v;
        driven_ = true;
      } else if (k == "mass") {
        if (!(v > 0)) illegal("mass " + text + " must be > 0 (kg)");
        mass_ = v;
      } else if (k == "damping") {
        if (!(v >= 0 && v < 1)) illegal("damping " + text + " must be in [0, 1)");
        alpha_ = v;
      } else if (k == "force_ramp") {
        if (!(v >= 0)) illegal("force_ramp " + text + " must be >= 0 (s)");
        force_ramp_ = v;
      } else {
        if (!(v >= 0)) illegal(k + " " + text + " must be >= 0 (s)");
        (k == "force_until" ? force_until_ : damping_until_) = v;
      }
      if (k != "force") motion.push_back(k);
      iarg += 2;
    } else if (k == "carry") {
      need(1);
      const int g = group->find(arg[iarg + 1]);
      if (g < 0) illegal("carry " + std::string(arg[iarg + 1]) + " is not a group ID");
      carry_id_ = arg[iarg + 1];
      carrybit_ = group->bitmask[g];
      iarg += 2;
    } else if (k == "skin") {
      need(1);
      skin_arg_ = num(iarg + 1);
      iarg += 2;
    } else if (k == "file") {
      need(1);
      file_ = arg[iarg + 1];
      iarg += 2;
    } else if (k == "every") {
      need(1);
      long long n;
      if (!to_int(arg[iarg + 1], n) || n < 1 || n > 2000000000)
        illegal("every " + std::string(arg[iarg + 1]) + " must be a whole number >= 1");
      every_ = static_cast<int>(n);
      iarg += 2;
    } else {
      illegal("unknown keyword " + k);
    }
  }
  if (!have_point) illegal("point is required");
  if (!have_normal) illegal("normal is required");
  if (every_ > 0 && file_.empty()) illegal("every needs file");
  const char *required[] = {"young", "poisson", "particle_young", "particle_poisson", "friction"};
  const double values[] = {material_.plane_young, material_.plane_poisson, material_.particle_young,
                           material_.particle_poisson, material_.friction};
  for (int k = 0; k < 5; k++)
    if (std::isnan(values[k])) illegal(std::string(required[k]) + " is required");
  const double len = std::sqrt(normal_[0] * normal_[0] + normal_[1] * normal_[1] + normal_[2] * normal_[2]);
  if (!(len > 0)) illegal("normal 0 0 0 has no direction");
  for (int c = 0; c < 3; c++) normal_[c] /= len;
  if (!driven_ && !motion.empty()) illegal(motion[0] + " needs force");  // it sets a force-driven motion only
  if (driven_ && std::isnan(mass_)) illegal("force needs mass");
  int along = 0;
  for (int c = 0; c < 3; c++)
    if (normal_[c] != 0.0) {
      along++;
      axis_ = c;
    }
  if (along != 1) axis_ = -1;
  // a carried atom gets the plane's velocity component exactly: one coordinate, no projection's round-off
  if (carrybit_ && axis_ < 0) illegal("carry " + carry_id_ + " needs a normal along x, y or z");
  for (int c = 0; c < 3; c++) velocity_[c] = driven_ ? 0.0 : prescribed_[c];  // a driven plane starts at rest
}

void FixTbbmPlane::init() {
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Fix tbbm/plane requires atom_style sphere (radius, rmass, omega, torque)");
  if (!law_.isSetUp()) error->all(FLERR, "Fix tbbm/plane: contact law not set up");
  law_.stopping();
  law_.starting();
}

void FixTbbmPlane::post_run() { law_.stopping(); }

/* ----------------------------------------------------------------------
   contacts of the local atoms with the plane at point_; stepping: update their state and move the
   plane by one step afterwards; else (setup) the loads of the stored state, nothing changed
------------------------------------------------------------------------- */

void FixTbbmPlane::evaluate(bool stepping) {
  const double dt = stepping ? update->dt : 0.0;
  double **x = atom->x, **v = atom->v, **omega = atom->omega, **f = atom->f, **torque = atom->torque;
  const double *radius = atom->radius, *rmass = atom->rmass;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  tbbm::Plane plane;
  for (int c = 0; c < 3; c++) {
    plane.point[c] = point_[c];
    plane.normal[c] = normal_[c];
    plane.velocity[c] = velocity_[c];
  }
  double sum[4] = {0.0, 0.0, 0.0, 0.0};
  if (stepping) {
    touch_.clear();
    stored_ = 0.0;
  }
  // radii that change would move the gaps the list was made for: every atom every step then
  const bool use_list = skin_ > 0 && !atom->radvary_flag;
  if (use_list && !list_valid()) build_list();
  const int n = use_list ? static_cast<int>(list_.size()) : nlocal;
  for (int j = 0; j < n; j++) {
    const int i = use_list ? list_[j] : j;  // increasing index either way: the same sums
    if (!(mask[i] & groupbit)) continue;
    // cheap rejection before building the element: apart, and no stored state to drop
    const double h = (x[i][0] - point_[0]) * normal_[0] + (x[i][1] - point_[1]) * normal_[1] +
                     (x[i][2] - point_[2]) * normal_[2];
    double *s = state_[i];
    if (!(radius[i] - h > 0) && s[0] == 0.0 && s[1] == 0.0 && s[2] == 0.0) continue;
    tbbm::ElementData e;
    e.id = atom->tag[i];
    e.radius = radius[i];
    e.mass = rmass[i];
    for (int c = 0; c < 3; c++) {
      e.position[c] = x[i][c];
      e.velocity[c] = v[i][c];
      e.angular_velocity[c] = omega[i][c];
    }
    double scratch[NS];
    double *props = s;
    if (!stepping) {
      memcpy(scratch, s, sizeof scratch);
      props = scratch;
    }
    const tbbm::PlaneContactResult r = law_.calculateForce(e, plane, dt, props);
    if (!r.in_contact) continue;
    const tbbm::ElementForces &p = r.particle;
    for (int c = 0; c < 3; c++) {
      f[i][c] += p.force[c] + p.dissipative_force[c];
      torque[i][c] += p.torque[c] + p.dissipative_torque[c];
      sum[c] += r.plane_force[c];
    }
    sum[3] += 1.0;
    if (stepping) {
      Touch t;
      t.i = i;
      for (int c = 0; c < 3; c++) {
        t.load[c] = p.force[c] + p.dissipative_force[c];
        t.load[3 + c] = p.torque[c] + p.dissipative_torque[c];
        t.v[c] = v[i][c];
        t.v[3 + c] = omega[i][c];
      }
      touch_.push_back(t);
      // elastic energy: Hertz (8/15) E* sqrt(r) delta^(5/2) and the tangential spring F_s^2 / (2 k_s)
      // (the reference's tbbm.reference.contacts.plane_contact_step)
      const double d = r.overlap, root = std::sqrt(radius[i] * d);
      const double ks = shear_coef_ * root;
      const double fs2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
      stored_ += (8.0 / 15.0) * estar_ * std::sqrt(radius[i]) * d * d * std::sqrt(d) + (ks > 0 ? fs2 / (2.0 * ks) : 0.0);
    }
  }
  for (int c = 0; c < 4; c++) local_[c] = sum[c];
  local_[4] = static_cast<double>(rebuilds_);
  for (int c = 0; c < 3; c++) eval_point_[c] = point_[c];
  eval_step_ = update->ntimestep;
}

/* ----------------------------------------------------------------------
   the velocity of this step's move of a force-driven plane (the reference engine's
   wall_velocity_step, its operations in its order): R = F min(1, t / force_ramp) - P (F from the
   first step when force_ramp is 0) with the particles' push
   P = -(f . n) of this step, Cundall's damping R (1 - alpha sign(R u')) at u' = u + dt R / (2 M),
   u += dt R / M; from force_until on the velocity keyword's
------------------------------------------------------------------------- */

void FixTbbmPlane::drive() {
  const double dt = update->dt;
  const double t = (update->ntimestep - 1) * dt;  // the start of the step, as fix tbbm/leapfrog's
  if (t >= force_until_) {
    for (int c = 0; c < 3; c++) velocity_[c] = prescribed_[c];
    return;
  }
  // the push of every processor's atoms; compute_vector reads these totals at this step
  MPI_Allreduce(local_, total_, 5, MPI_DOUBLE, MPI_SUM, world);
  total_step_ = eval_step_;
  const double push = -(total_[0] * normal_[0] + total_[1] * normal_[1] + total_[2] * normal_[2]);
  double resultant = force_ * tbbm::rampFactor(t, force_ramp_) - push;
  const double alpha = tbbm::dampingAt(alpha_, t, damping_until_);
  if (alpha > 0) {
    const double predicted = speed_ + 0.5 * dt * resultant / mass_;
    const double rate = resultant * predicted;
    resultant = resultant * (1.0 - alpha * (rate > 0 ? 1.0 : (rate < 0 ? -1.0 : 0.0)));
  }
  speed_ = speed_ + dt * resultant / mass_;
  for (int c = 0; c < 3; c++) velocity_[c] = speed_ * normal_[c];
}

// the carried local atoms move with the plane along its axis (fix tbbm/leapfrog keeps a blocked
// component's velocity, so they travel velocity x dt in this step, as the plane's point)
void FixTbbmPlane::carry() {
  if (!carrybit_) return;
  double **v = atom->v;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double u = velocity_[axis_];
  for (int i = 0; i < nlocal; i++)
    if (mask[i] & carrybit_) v[i][axis_] = u;
}

/* ----------------------------------------------------------------------
   candidate list (see the top of this file)
------------------------------------------------------------------------- */

bool FixTbbmPlane::neighbor_bounds_displacement() const {
  // LIGGGHTS rebuilds its lists as soon as an atom moved half the neighbor skin since the last
  // build, checked every step, over all local atoms, in a box whose change does not shrink that trigger
  const bool box_moves = domain->box_change && (domain->xperiodic || domain->yperiodic || domain->zperiodic);
  return neighbor->dist_check && neighbor->every == 1 && neighbor->delay == 0 && !neighbor->build_once &&
         !neighbor->includegroup && !box_moves;
}

void FixTbbmPlane::build_list() {
  double **x = atom->x;
  const double *radius = atom->radius;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const bool measured = !neighbor_bounds_displacement();
  list_.clear();
  if (measured) ref_x_.resize(3 * static_cast<size_t>(nlocal));
  else ref_x_.clear();
  measured_ = measured;
  double extent = skin_;  // the largest sum of |coordinates| (+ radius), for the round-off allowance
  for (int i = 0; i < nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double h = (x[i][0] - point_[0]) * normal_[0] + (x[i][1] - point_[1]) * normal_[1] +
                     (x[i][2] - point_[2]) * normal_[2];  // as in evaluate
    const double *s = state_[i];
    if (!(h - radius[i] >= skin_) || s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0) list_.push_back(i);
    extent = std::max(extent, std::fabs(x[i][0]) + std::fabs(x[i][1]) + std::fabs(x[i][2]) + radius[i]);
    if (measured)
      for (int c = 0; c < 3; c++) ref_x_[3 * static_cast<size_t>(i) + c] = x[i][c];
  }
  for (int c = 0; c < 3; c++) ref_point_[c] = point_[c];
  // the rounding of the subtractions and products here and in the criterion: a few ulps
  margin_ = 16 * DBL_EPSILON * (extent + std::fabs(point_[0]) + std::fabs(point_[1]) + std::fabs(point_[2]) + skin_);
  at_build_ = neighbor->ago == 0;
  ncalls_ = neighbor->ncalls;
  nlocal_ = nlocal;
  listed_ = true;
  rebuilds_++;
}

bool FixTbbmPlane::list_valid() {
  if (!listed_ || atom->nlocal != nlocal_ || neighbor->ncalls != ncalls_) return false;
  const double travel = (point_[0] - ref_point_[0]) * normal_[0] + (point_[1] - ref_point_[1]) * normal_[1] +
                        (point_[2] - ref_point_[2]) * normal_[2];  // the plane's travel towards the atoms
  double towards = 0.0;  // bound on any local atom's displacement towards the plane
  if (!measured_) {
    if (!neighbor_bounds_displacement()) return false;
    towards = (at_build_ ? 0.5 : 1.0) * neighbor->skin;
  } else {
    double **x = atom->x;
    const int *mask = atom->mask;
    for (int i = 0; i < atom->nlocal; i++) {
      if (!(mask[i] & groupbit)) continue;
      const double *r = &ref_x_[3 * static_cast<size_t>(i)];
      const double d = -((x[i][0] - r[0]) * normal_[0] + (x[i][1] - r[1]) * normal_[1] + (x[i][2] - r[2]) * normal_[2]);
      if (!(d <= towards)) towards = d;  // a NaN forces a rebuild
    }
  }
  return towards + travel < skin_ - margin_;
}

void FixTbbmPlane::setup(int) {
  // the skin of this run; the list is made anew (atoms may have been changed between runs)
  if (skin_arg_ < 0) {
    double rmin = INFINITY, all;
    for (int i = 0; i < atom->nlocal; i++)
      if (atom->mask[i] & groupbit) rmin = std::min(rmin, atom->radius[i]);
    MPI_Allreduce(&rmin, &all, 1, MPI_DOUBLE, MPI_MIN, world);
    skin_ = std::isfinite(all) ? 0.5 * all : 0.0;
  } else {
    skin_ = skin_arg_;
  }
  listed_ = false;
  ref_x_.clear();
  evaluate(false);
}

void FixTbbmPlane::post_force(int) {
  tbbm_timer::Scope timed(hook_seconds_);
  evaluate(true);
  if (driven_) drive();
  carry();
  for (int c = 0; c < 3; c++) point_[c] += velocity_[c] * update->dt;
}

void FixTbbmPlane::end_of_step() {
  if (every_ > 0 && update->ntimestep % every_ == 0) write_row();
}

tbbm::UnbalancedForce FixTbbmPlane::step_scale() const {
  tbbm::UnbalancedForce scale;
  for (const Touch &t : touch_)
    scale.addInteraction(std::sqrt(t.load[0] * t.load[0] + t.load[1] * t.load[1] + t.load[2] * t.load[2]));
  return scale;
}

void FixTbbmPlane::step_energy(double &work, double &into, double &stored, double &work_ahead, double &into_ahead) {
  // the reference engine's wall energies: the particles' loads F, M of this step at the mid-step
  // velocities; external work F . v_wall dt (the wall's push on its path, v_wall the velocity of this
  // step's move: a driven plane's after its update), and what the
  // particles and the wall put into the contact, -(F . (v_mid - v_wall) + M . w_mid) dt
  const double dt = update->dt;
  double **v = atom->v, **omega = atom->omega;
  work = into = work_ahead = into_ahead = 0.0;
  for (const Touch &t : touch_) {
    double p = 0.0, q = 0.0, qa = 0.0;
    for (int c = 0; c < 3; c++) {
      const double vm = 0.5 * (t.v[c] + v[t.i][c]), wm = 0.5 * (t.v[3 + c] + omega[t.i][c]);
      p += t.load[c] * velocity_[c];
      q += t.load[c] * (vm - velocity_[c]) + t.load[3 + c] * wm;
      qa += t.load[c] * (v[t.i][c] - velocity_[c]) + t.load[3 + c] * omega[t.i][c];
    }
    work += p * dt;
    into -= q * dt;
    work_ahead += 0.5 * dt * p;
    into_ahead -= 0.5 * dt * qa;
  }
  stored = stored_;
}

/* ----------------------------------------------------------------------
   rows file: one line per row step (collective): the force on the plane, the contacts and the
   point after the step, as the reference's records read them
------------------------------------------------------------------------- */

void FixTbbmPlane::write_row() {
  if (file_.empty()) error->all(FLERR, "Fix tbbm/plane: a row needs the file keyword");
  const long long step = update->ntimestep;
  if (step == row_step_) return;
  double tot[4];
  for (int k = 0; k < 4; k++) tot[k] = compute_vector(k);
  row_step_ = step;
  int ok = 1;
  if (comm->me == 0) {
    if (!fp_) {
      fp_ = fopen(file_.c_str(), restarted_ ? "a" : "w");
      if (fp_ && !restarted_) fprintf(fp_, "# step fx fy fz contacts px py pz (force on the plane, N; point after the step, m)\n");
    }
    if (!fp_) ok = 0;
    else {
      fprintf(fp_, "%lld %.17g %.17g %.17g %d %.17g %.17g %.17g\n", step, tot[0], tot[1], tot[2],
              static_cast<int>(tot[3]), point_[0], point_[1], point_[2]);
      fflush(fp_);
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, world);
  if (!ok) error->all(FLERR, ("Fix tbbm/plane: cannot write " + file_).c_str());
}

int FixTbbmPlane::modify_param(int narg, char **arg) {
  if (strcmp(arg[0], "row") == 0) {
    write_row();
    return 1;
  }
  return 0;
}

double FixTbbmPlane::compute_vector(int n) {
  // collective: every rank evaluates the same variables at the same step
  if (total_step_ != eval_step_) {
    MPI_Allreduce(local_, total_, 5, MPI_DOUBLE, MPI_SUM, world);
    total_step_ = eval_step_;
  }
  if (n >= 0 && n < 4) return total_[n];
  if (n >= 4 && n < 7) return eval_point_[n - 4];
  if (n >= 7 && n < 10) return point_[n - 7];
  if (n == 10) return total_[4];
  return 0.0;
}

/* ----------------------------------------------------------------------
   per-atom state: grow, copy, exchange, restart
------------------------------------------------------------------------- */

void FixTbbmPlane::grow_arrays(int nmax) { memory->grow(state_, nmax, NS, "tbbm/plane:state"); }

void FixTbbmPlane::copy_arrays(int i, int j, int) { memcpy(state_[j], state_[i], sizeof(double) * NS); }

void FixTbbmPlane::set_arrays(int i) {
  for (int c = 0; c < NS; c++) state_[i][c] = 0.0;
}

int FixTbbmPlane::pack_exchange(int i, double *buf) {
  memcpy(buf, state_[i], sizeof(double) * NS);
  return NS;
}

int FixTbbmPlane::unpack_exchange(int nlocal, double *buf) {
  memcpy(state_[nlocal], buf, sizeof(double) * NS);
  return NS;
}

int FixTbbmPlane::pack_restart(int i, double *buf) {
  buf[0] = NS + 1;
  memcpy(buf + 1, state_[i], sizeof(double) * NS);
  return NS + 1;
}

void FixTbbmPlane::unpack_restart(int nlocal, int nth) {
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  m++;
  memcpy(state_[nlocal], &extra[nlocal][m], sizeof(double) * NS);
}

int FixTbbmPlane::size_restart(int) { return NS + 1; }

int FixTbbmPlane::maxsize_restart() { return NS + 1; }

void FixTbbmPlane::write_restart(FILE *fp) {
  if (comm->me == 0) {
    double list[RESTART_SIZE] = {NAN, RESTART_LAYOUT, point_[0], point_[1], point_[2],
                                 velocity_[0], velocity_[1], velocity_[2], speed_};
    int size = sizeof(list);
    fwrite(&size, sizeof(int), 1, fp);
    fwrite(list, sizeof(double), RESTART_SIZE, fp);
  }
}

void FixTbbmPlane::restart(char *buf) {
  const double *list = reinterpret_cast<const double *>(buf);
  if (!std::isnan(list[0])) {  // written before the speed: the point only, enough for a prescribed plane
    if (driven_)
      error->all(FLERR, "Fix tbbm/plane: restart file written before force-driven planes (the point only, no "
                        "speed): a force-driven plane cannot continue from it; start from the data file");
    for (int c = 0; c < 3; c++) point_[c] = eval_point_[c] = list[c];
  } else {
    if (list[1] != RESTART_LAYOUT) {
      char msg[160];
      snprintf(msg, sizeof msg, "Fix tbbm/plane: restart file written with another layout (%g, this build's is %g)",
               list[1], RESTART_LAYOUT);
      error->all(FLERR, msg);
    }
    for (int c = 0; c < 3; c++) point_[c] = eval_point_[c] = list[2 + c];
    if (driven_) {  // a prescribed plane takes its velocity from the new command, as before
      for (int c = 0; c < 3; c++) velocity_[c] = list[5 + c];
      speed_ = list[8];
    }
  }
  restarted_ = 1;
}

double FixTbbmPlane::memory_usage() { return static_cast<double>(atom->nmax) * NS * sizeof(double); }
