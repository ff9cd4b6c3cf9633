// What every host needs around the laws, written once in C++ (the NumPy twin is the reference
// engine, python/tbbm/reference/engine.py): the leap-frog step of a sphere with non-viscous
// damping, kinetic energy, the unbalanced-force ratio and the energy balance.
// Hosts with their own integrator (YADE's NewtonIntegrator) use only the energy and force parts.
// Plain functions on flat arrays, no allocation; the arithmetic order is part of the contract
// (hosts compare runs bit for bit), see bond-algorithm.md section 4.
#pragma once

#include <cstddef>

namespace tbbm {

// Blocked degrees of freedom of a particle, YADE's bit order (State::DOF_X ... DOF_RZ):
// bit c (c = 0, 1, 2) the translation along x, y, z; bit 3 + c the rotation about it.
constexpr int kBlockedTranslation = 0x07;
constexpr int kBlockedRotation = 0x38;

// Work and dissipation of leap-frog steps [J], added to component by component (one running sum
// per quantity), so a host that loops its particles in its own order keeps its own bits.
struct StepPower {
    double work = 0.0;        // external loads and gravity on the mid-step velocities
    double dissipated = 0.0;  // removed by the non-viscous damping
    // The parts of work and dissipated that lie after the instant of the step's forces (the same powers
    // on v(n+1/2), times dt / 2): a host's energy columns are at that instant, so it reports its running
    // sums less these of the last step (a trapezoid rule over whole steps, second order in dt).
    double work_ahead = 0.0;
    double dissipated_ahead = 0.0;
    double kinetic = 0.0;  // kinetic energy at the whole-step velocities (kineticEnergyWholeStep)
};

// Section 4: Cundall's non-viscous damping of one load component, f (1 - alpha sign(f rate)),
// with rate = v + dt f / (2 m) (the velocity the undamped load would give at mid-step).
double nonViscousDamping(double load, double rate, double alpha) noexcept;

// Section 4: the damping coefficient of the step that starts at time t (damping acts while
// t < until; alpha = 0 afterwards: the scenes' damping_until switch).
inline double dampingAt(double alpha, double t, double until) noexcept { return alpha > 0 && t < until ? alpha : 0.0; }

// Section 4: one leap-frog step of one sphere, in place. x (3), v, w (3, the n-1/2 values on
// entry, n+1/2 on return), q (4, w x y z; may be null: no orientation). force / moment: the total
// load of step n (laws plus external); ext_force / ext_moment: its external part (for the work).
// Damping (alpha > 0) per component on force and moment; a = f_d/m + g (gravity after damping);
// blocked components get a = 0 (keep their velocity); v, w, then x, then q <- quat(|w| dt, w/|w|) q.
// power.work += (f_ext v_mid + m_ext w_mid + m g v_mid) dt, power.dissipated += -(f_d - f) v_mid dt
// (and the moments'; free components only), v_mid = (v_n-1/2 + v_n+1/2) / 2, their parts after the step's instant (the same
// on v_n+1/2, times 1/2) in work_ahead and dissipated_ahead, and power.kinetic += the kinetic energy at
// v_mid, w_mid: with these the balance at the step's instant closes to O(dt^2) for a sphere driven by
// external loads alone, exactly for constant ones (tested).
void leapfrogSphere(double x[3], double v[3], double w[3], double q[4], const double force[3], const double moment[3],
                    const double ext_force[3], const double ext_moment[3], double mass, double inertia, int blocked,
                    const double gravity[3], double alpha, double dt, StepPower& power) noexcept;

// Kinetic energy of a sphere, translational plus rotational, (m |v|^2 + I |w|^2) / 2 [J].
double kineticEnergy(double mass, double inertia, const double v[3], const double w[3]) noexcept;
// The same at the instant of a leap-frog step's forces (the time series' kinetic_energy), that of the
// whole-step velocities (v_before + v_after) / 2 = v_n-1/2 + dt a_n / 2, the instant of the step's bond
// and contact energies: their sum then errs by O(dt^2), not by the first-order m v . a dt / 2 of the
// half-step velocities. v_before, w_before: the velocities the step starts with; v_after, w_after: ends with.
double kineticEnergyWholeStep(double mass, double inertia, const double v_before[3], const double v_after[3],
                              const double w_before[3], const double w_after[3]) noexcept;
// Sum over n spheres: mass, inertia (n), v, w (3n, row-major), in index order.
double kineticEnergy(std::size_t n, const double* mass, const double* inertia, const double* v, const double* w) noexcept;

// Work of a constant load over leap-frog steps, from the end states alone: sum_n v_mid dt =
// (x_N - x_0) - dt (v_N - v_0) / 2, so W = sum_k load_k . (dx_k - dt dv_k / 2) over n particles
// (load, dx, dv: 3n, row-major). Exact for forces and gravity; for a moment use the rotation
// vector as dx (exact for a fixed axis). Hosts that do not see the mid-step velocities use it.
double leapfrogWork(std::size_t n, const double* load, const double* dx, const double* dv, double dt) noexcept;

// YADE's unbalanced-force ratio (the static criterion): mean |net force| over the movable
// particles / mean interaction force magnitude; net = force + m g over the unblocked translation
// components, movable = some translation unblocked. Four sums, doubles so that a host can reduce
// them across processes in one call before ratio().
struct UnbalancedForce {
    double residual_sum = 0.0;  // N, sum of |net| over movable particles
    double movable = 0.0;       // number of movable particles
    double scale_sum = 0.0;     // N, sum of the interaction force magnitudes (bonds, contacts, planes, loads)
    double scale_count = 0.0;   // number of them

    void addParticle(const double force[3], double mass, const double gravity[3], int blocked) noexcept;
    void addInteraction(double magnitude) noexcept {
        scale_sum += magnitude;
        scale_count += 1.0;
    }
    // Another part's sums (one kind of interaction, one rank) added in, member by member: a host
    // that sums each kind on its own and then the kinds in a fixed order keeps its own bits.
    void add(const UnbalancedForce& part) noexcept {
        residual_sum += part.residual_sum;
        movable += part.movable;
        scale_sum += part.scale_sum;
        scale_count += part.scale_count;
    }
    // 0 when nothing is movable or there is no interaction force; the scale is floored at 1e-300.
    double ratio() const noexcept;
};

// The unbalanced-load ratio of structures (the static criterion of scenes with members): forces and
// moments together, moments over a length (the mean bond length), so that a member bent by end moments
// alone, whose bonds carry almost no force, still has a scale. Per particle with some free component
// (translation or rotation): |net force| + |net moment| / length over the free components; ratio = their
// mean / ((scale_sum + moment_scale_sum / length) / scale_count). Sums in doubles, reducible across ranks.
struct UnbalancedLoad {
    double residual_sum = 0.0;      // N, sum of |net force| + |net moment| / length over movable particles
    double movable = 0.0;           // number of particles with a free component
    double scale_sum = 0.0;         // N, interaction force magnitudes (bonds, contacts, planes, loads)
    double moment_scale_sum = 0.0;  // N m, |end moment| of the intact bonds and |external moment|s
    double scale_count = 0.0;       // number of interaction forces

    void addParticle(const double force[3], const double moment[3], double mass, const double gravity[3], int blocked,
                     double length) noexcept;
    double ratio(double length) const noexcept;  // 0 when nothing is movable or nothing pushes
};

// The energy balance every host reports (timeseries.csv: dissipated_energy, external_work).
// A host that sees each step's power (an integrator of its own, LIGGGHTS) accumulates the work and
// the measured dissipation; a host that does not (YADE) takes the dissipated energy as the
// remainder W_ext + K_0 - K - U_bond - U_contact, which also holds the integrator's energy error.
struct EnergyBalance {
    double kinetic0 = 0.0;       // J, kinetic energy at the start
    double external_work = 0.0;  // J, accumulated
    double dissipated = 0.0;     // J, measured parts accumulated (damping, contact losses, released bond energy)

    void addStep(double work, double dissipated_now) noexcept {
        external_work += work;
        dissipated += dissipated_now;
    }
    // What went into an elastic store (contacts, platens) this step and is not stored now was lost.
    static double storeLoss(double input, double stored_now, double stored_before) noexcept {
        return input - (stored_now - stored_before);
    }
    // The dissipated energy as the balance remainder, with `work` the external work up to now.
    double remainder(double work, double kinetic, double bond_energy, double contact_energy) const noexcept {
        return work + kinetic0 - kinetic - bond_energy - contact_energy;
    }
};

}  // namespace tbbm
