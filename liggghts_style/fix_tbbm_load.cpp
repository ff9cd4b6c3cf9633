/* fix tbbm/load: see fix_tbbm_load.h and doc/fix_tbbm_load.md. */

#include "fix_tbbm_load.h"
#include "tbbm_parse.h"
#include "tbbm_rows.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "tbbm/structural_loads.hpp"

using namespace LAMMPS_NS;

FixTbbmLoad::FixTbbmLoad(LAMMPS *lmp, int narg, char **arg)
    : Fix(lmp, narg, arg), intensity_(NAN), ramp_(0.0), scale_(0.0) {
  axis_[0] = axis_[1] = 0.0;
  axis_[2] = 1.0;
  if (narg < 4) illegal("needs a kind: dead, line or pressure");
  kind_ = arg[3];
  if (kind_ != "dead" && kind_ != "line" && kind_ != "pressure")
    illegal("kind " + kind_ + " must be dead, line or pressure");
  int iarg = 4;
  while (iarg < narg) {
    const std::string k(arg[iarg]);
    auto need = [&](int n) {
      if (iarg + n >= narg) illegal(k + " needs " + std::to_string(n) + " value" + (n > 1 ? "s" : ""));
    };
    auto num = [&](const char *text) {
      double v;
      if (!tbbm_parse::to_number(text, v)) illegal(k + " " + text + " is not a finite number");
      return v;
    };
    if (k == "file") { need(1); file_ = arg[iarg + 1]; iarg += 2; }
    else if (k == "intensity") { need(1); intensity_ = num(arg[iarg + 1]); iarg += 2; }
    else if (k == "ramp") {
      need(1); ramp_ = num(arg[iarg + 1]);
      if (ramp_ < 0) illegal("ramp " + std::string(arg[iarg + 1]) + " must be >= 0");
      iarg += 2;
    } else if (k == "axis") {
      need(3);
      for (int c = 0; c < 3; c++) axis_[c] = num(arg[iarg + 1 + c]);
      iarg += 4;
    } else illegal("unknown keyword " + k);
  }
  if (file_.empty()) illegal("file is required (the load's nodes)");
  if (kind_ == "dead") {
    if (!std::isnan(intensity_)) illegal("intensity is for line and pressure loads (a dead load's file holds its forces)");
  } else if (std::isnan(intensity_)) {
    illegal("intensity is required for a " + kind_ + " load (" + (kind_ == "line" ? "N/m" : "Pa") + ")");
  }
  if (kind_ == "line") {
    const double n = std::sqrt(axis_[0] * axis_[0] + axis_[1] * axis_[1] + axis_[2] * axis_[2]);
    if (!(n > 0)) illegal("axis must be a non-zero direction");
    for (int c = 0; c < 3; c++) axis_[c] /= n;  // the reference normalises the same way
  }
  read_file();
  scalar_flag = 1;
  global_freq = 1;
  extscalar = 0;
}

void FixTbbmLoad::illegal(const std::string &what) {
  const std::string msg = "Illegal fix tbbm/load command: " + what;
  error->all(FLERR, msg.c_str());
  throw std::runtime_error(msg);
}

// file lines: dead "ID fx fy fz mx my mz"; line "ID_i ID_j" (a segment, in order along the member);
// pressure "ID_a ID_b ID_c" (a triangle, right-handed towards the side the pressure pushes). Rank 0
// reads it and every rank gets the same lists.
void FixTbbmLoad::read_file() {
  const int width = kind_ == "dead" ? 7 : kind_ == "line" ? 2 : 3;
  const std::string kind = kind_;
  const int maxtag = atom->map_tag_max;
  std::string bad;
  const std::vector<double> flat = tbbm_rows::broadcast(file_, world,
      [&](const std::vector<std::string> &w, std::vector<double> &out) -> std::string {
        if (static_cast<int>(w.size()) != width)
          return "a " + kind + " load expects " + std::to_string(width) + " values";
        for (int c = 0; c < width; c++) {
          double v;
          long long t;
          const bool is_id = kind != "dead" || c == 0;
          if (is_id ? !(tbbm_parse::to_int(w[c].c_str(), t) && t >= 1 && t <= maxtag)
                    : !tbbm_parse::to_number(w[c].c_str(), v))
            return w[c] + " is not " + (is_id ? "an atom ID" : "a finite number");
          out.push_back(is_id ? static_cast<double>(t) : v);
        }
        return "";
      }, bad);
  if (!bad.empty()) illegal("file " + bad);
  const int n = static_cast<int>(flat.size());
  if (n == 0) illegal("file " + file_ + " holds no " + (kind_ == "dead" ? "node" : kind_ == "line" ? "segment" : "triangle"));
  node_of_tag_.assign(static_cast<size_t>(atom->map_tag_max) + 1, -1);
  auto node = [&](double tag) {
    const int t = static_cast<int>(tag);
    if (node_of_tag_[t] < 0) {
      node_of_tag_[t] = static_cast<std::int32_t>(tags_.size());
      tags_.push_back(t);
    }
    return node_of_tag_[t];
  };
  for (int r = 0; r < n; r += width) {
    if (kind_ == "dead") {
      const int before = static_cast<int>(tags_.size());
      node(flat[r]);
      if (static_cast<int>(tags_.size()) == before) illegal("file " + file_ + ": atom ID " + std::to_string(static_cast<int>(flat[r])) + " repeats");
      for (int c = 1; c < 7; c++) dead_.push_back(flat[r + c]);
    } else {
      for (int c = 0; c < width; c++) items_.push_back(node(flat[r + c]));
    }
  }
  const size_t nn = tags_.size();
  x_.assign(3 * nn, 0.0);
  f_.assign(3 * nn, 0.0);
  m_.assign(3 * nn, 0.0);
}

void FixTbbmLoad::evaluate(double t) {
  scale_ = tbbm::rampFactor(t, ramp_);
  const size_t nn = tags_.size();
  if (kind_ == "dead") {
    for (size_t k = 0; k < nn; k++)
      for (int c = 0; c < 3; c++) {
        f_[3 * k + c] = scale_ * dead_[6 * k + c];
        m_[3 * k + c] = scale_ * dead_[6 * k + 3 + c];
      }
    return;
  }
  // every node's position on every rank: each is owned by one rank, the others add +0.0 (exact)
  std::vector<double> mine(3 * nn, 0.0);
  for (size_t k = 0; k < nn; k++) {
    const int i = atom->map(tags_[k]);
    if (i >= 0 && i < atom->nlocal)
      for (int c = 0; c < 3; c++) mine[3 * k + c] = atom->x[i][c];
  }
  MPI_Allreduce(mine.data(), x_.data(), static_cast<int>(3 * nn), MPI_DOUBLE, MPI_SUM, world);
  std::vector<double> full(3 * nn, 0.0);
  if (kind_ == "line")
    tbbm::addFollowerLineLoad(x_.data(), items_.data(), items_.size() / 2, intensity_, axis_, full.data());
  else
    tbbm::addFollowerPressure(x_.data(), items_.data(), items_.size() / 3, intensity_, full.data());
  for (size_t k = 0; k < 3 * nn; k++) f_[k] = scale_ * full[k];  // the reference's scale x follower forces
}

void FixTbbmLoad::add_to(int i, double force[3], double moment[3]) const {
  const int t = static_cast<int>(atom->tag[i]);
  if (t < 0 || t >= static_cast<int>(node_of_tag_.size())) return;
  const int k = node_of_tag_[t];
  if (k < 0) return;
  for (int c = 0; c < 3; c++) {
    force[c] += f_[3 * k + c];
    moment[c] += m_[3 * k + c];
  }
}

// the ramp factor of the last evaluated step
double FixTbbmLoad::compute_scalar() { return scale_; }
