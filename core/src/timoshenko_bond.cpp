#include "tbbm/timoshenko_bond.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <string>
#include <utility>

#include "tbbm/strengths.hpp"
#include "vec3.hpp"

#ifdef __AVX__
#include <immintrin.h>
#endif

namespace tbbm {

using namespace detail;

BondSection bondSection(double E, double nu, double fs, double r, double L0) noexcept {
    BondSection s{};
    s.r = r;
    s.A = M_PI * r * r;                 // eqs 11-14: solid circular section
    s.I = M_PI * r * r * r * r / 4.0;
    s.J = M_PI * r * r * r * r / 2.0;
    s.G = E / (2.0 * (1.0 + nu));
    s.Phi = 12.0 * E * s.I * fs / (s.G * s.A * L0 * L0);  // eqs 11-14: shear-deformation parameter
    s.k = E * s.I / L0;
    s.K1 = E * s.A / L0;                                  // eqs 3-10: axial
    s.K2 = 12.0 * s.k / (L0 * L0 * (1.0 + s.Phi));        // eqs 3-10: transverse
    s.K3 = 6.0 * s.k / (L0 * (1.0 + s.Phi));              // eqs 3-10: shear-bending coupling
    s.K4 = s.G * s.J / L0;                                // eqs 3-10: twist
    s.K5 = s.k * (4.0 + s.Phi) / (1.0 + s.Phi);           // eqs 3-10: bending, same end
    s.K6 = s.k * (2.0 - s.Phi) / (1.0 + s.Phi);           // eqs 3-10: bending, far end (< 0 when Phi > 2)
    return s;
}

void initialFrame(const Vec3& e1, double Q[9]) noexcept {
    const Vec3 c = cross(Vec3{0.0, 0.0, 1.0}, e1);  // eqs 21-23: y = Z x x
    const double nc = norm(c);
    const Vec3 e2 = nc < 1e-12 ? Vec3{0.0, 1.0, 0.0} : scale(c, 1.0 / nc);  // collinear with Z
    const Vec3 e3 = cross(e1, e2);                                          // eqs 21-23
    for (int i = 0; i < 3; ++i) {
        Q[i] = e1[i];
        Q[3 + i] = e2[i];
        Q[6 + i] = e3[i];
    }
}

BondEnergy bondEnergy(const double F[12], const double K[6]) noexcept {
    const double K1 = K[0], K4 = K[3], K5 = K[4], K6 = K[5];
    const double D = K5 * K5 - K6 * K6;  // = 12 k^2 / (1 + Phi) > 0
    const double inv2D = 0.5 / D;
    auto plane = [&](double Ma, double Mb) { return (K5 * (Ma * Ma + Mb * Mb) - 2.0 * K6 * Ma * Mb) * inv2D; };
    BondEnergy e;
    e.axial = F[6] * F[6] / (2.0 * K1);
    e.twist = F[9] * F[9] / (2.0 * K4);
    // End moments against end rotations relative to the chord (eq 3 condensed), planes x-z and x-y.
    e.bending = plane(F[4], F[10]) + plane(F[5], F[11]);
    e.total = e.axial + e.twist + e.bending;
    return e;
}

// ---------------------------------------------------------------- life cycle

namespace {

void requirePositive(const char* key, double v) {
    if (!(v > 0) || !std::isfinite(v)) throw ParameterError(key, v, "must be > 0 and finite");
}
void requireNonNegative(const char* key, double v) {
    if (!(v >= 0) || !std::isfinite(v)) throw ParameterError(key, v, "must be >= 0 and finite");
}
void requireStrength(const char* key, double v) {
    if (!(v > 0)) throw ParameterError(key, v, "must be > 0 (inf: never fails in this mode)");
}

}  // namespace

void TimoshenkoBeamBond::setup(const BondParameters& p) {
    if (running_) throw std::logic_error("TimoshenkoBeamBond::setup called between starting() and stopping()");
    requirePositive("bond.young", p.young);
    if (!(p.poisson >= 0 && p.poisson < 0.5))
        throw ParameterError("bond.poisson", p.poisson, "must be in [0, 0.5)");
    requirePositive("bond.shear_form_factor", p.shear_form_factor);
    requireNonNegative("bond.radius", p.radius);
    requirePositive("bond.radius_multiplier", p.radius_multiplier);
    requirePositive("bond.contact_radius_multiplier", p.contact_radius_multiplier);
    requireStrength("bond.tensile_strength", p.tensile_strength);
    requireStrength("bond.compressive_strength", p.compressive_strength);
    requireStrength("bond.shear_strength", p.shear_strength);
    requireNonNegative("bond.cov_compressive", p.cov_compressive);
    requireNonNegative("bond.cov_tensile", p.cov_tensile);
    requireNonNegative("bond.cov_shear", p.cov_shear);
    if (p.frame_rule != FrameRule::Carried && p.frame_rule != FrameRule::Paper)
        throw ParameterError("bond.frame_rule", std::to_string(static_cast<int>(p.frame_rule)),
                             "must be carried or paper");
    if (p.strength_limit != StrengthLimit::Clip && p.strength_limit != StrengthLimit::Truncate)
        throw ParameterError("bond.strength_limit", std::to_string(static_cast<int>(p.strength_limit)),
                             "must be clip or truncate");
    p_ = p;
    breakable_ = std::isfinite(p.tensile_strength) || std::isfinite(p.compressive_strength) ||
                 std::isfinite(p.shear_strength);
    set_up_ = true;
}

void TimoshenkoBeamBond::starting() {
    if (!set_up_) throw std::logic_error("TimoshenkoBeamBond::starting called before setup");
    running_ = true;
}

void TimoshenkoBeamBond::stopping() noexcept { running_ = false; }

const std::vector<PropertyDeclaration>& TimoshenkoBeamBond::contactProperties() {
    static const std::vector<PropertyDeclaration> props = {
        {"frame", 9, "-", 0.0},
        {"force_local", 12, "N,N*m", 0.0},
        {"length0", 1, "m", 0.0},
        {"stiffness", 6, "N/m,N/m,N,N*m,N*m,N*m", 0.0},
        {"failure", 1, "-", 0.0},
        {"section", 4, "m,m^2,m^4,m^4", 0.0},
        {"strength", 3, "Pa", 0.0},
        {"overlap0", 1, "m", 0.0},
        {"stress", 3, "Pa", 0.0},
        {"release", 1, "-", 0.0},
        {"release_stiffness", 1, "N/m", 0.0},
    };
    return props;
}

int TimoshenkoBeamBond::offset(const std::string& name) {
    int off = 0;
    for (const auto& d : contactProperties()) {
        if (d.name == name) return off;
        off += d.elements;
    }
    throw std::out_of_range("TimoshenkoBeamBond: unknown contact property '" + name + "'");
}

bool TimoshenkoBeamBond::withinBondingRange(const ElementData& a, const ElementData& b) const noexcept {
    return norm(sub(b.position, a.position)) <= p_.contact_radius_multiplier * (a.radius + b.radius);  // eqs 1-2
}

// ---------------------------------------------------------------- creation (section 1)

void TimoshenkoBeamBond::initialiseBond(const ElementData& a_in, const ElementData& b_in, double* props) const {
    if (!set_up_) throw std::logic_error("TimoshenkoBeamBond::initialiseBond called before setup");
    if (a_in.id == b_in.id)
        throw std::invalid_argument("bond between element " + std::to_string(a_in.id) + " and itself");
    const bool swapped = a_in.id > b_in.id;
    const ElementData& a = swapped ? b_in : a_in;  // canonical: a has the smaller id
    const ElementData& b = swapped ? a_in : b_in;
    for (const ElementData* e : {&a, &b})
        if (!(e->radius > 0) || !std::isfinite(e->radius))
            throw std::invalid_argument("bond " + std::to_string(a.id) + "-" + std::to_string(b.id) +
                                        ": radius of element " + std::to_string(e->id) + " = " +
                                        formatNumber(e->radius) + ": must be > 0 and finite");
    const Vec3 d = sub(b.position, a.position);
    const double L0 = norm(d);
    if (!(L0 > 0) || !std::isfinite(L0))
        throw std::invalid_argument("bond " + std::to_string(a.id) + "-" + std::to_string(b.id) +
                                    ": initial length L0 = " + formatNumber(L0) + ": must be > 0 (distinct centres)");

    std::fill(props, props + kPropertySize, 0.0);
    initialFrame(scale(d, 1.0 / L0), props + kFrame);
    props[kLength0] = L0;
    // eq 31, or an absolute radius (choice: the paper's beam uses r = 0.1 m whatever the particles).
    const double r = p_.radius > 0 ? p_.radius : p_.radius_multiplier * std::min(a.radius, b.radius);
    const BondSection s = bondSection(p_.young, p_.poisson, p_.shear_form_factor, r, L0);
    double* K = props + kStiffness;
    K[0] = s.K1; K[1] = s.K2; K[2] = s.K3; K[3] = s.K4; K[4] = s.K5; K[5] = s.K6;
    double* sec = props + kSection;
    sec[0] = s.r; sec[1] = s.A; sec[2] = s.I; sec[3] = s.J;
    const BondStrengths S = drawBondStrengths(p_.seed, a.id, b.id, p_.tensile_strength, p_.compressive_strength,
                                              p_.shear_strength, p_.cov_tensile, p_.cov_compressive, p_.cov_shear,
                                              p_.strength_limit);
    props[kStrength + 0] = S.tensile;
    props[kStrength + 1] = S.compressive;
    props[kStrength + 2] = S.shear;
    props[kOverlap0] = std::max(0.0, a.radius + b.radius - L0);  // stress-free start, kept for a later contact
    props[kFailure] = NotFailed;
}

// ---------------------------------------------------------------- one step (section 2)

namespace {

// The step's arithmetic is written once, as templates on the lane type T: double for one bond (the
// single call, hinges, the rare cases) and Lanes, four bonds in one AVX register, for the batch. Every
// operation is an IEEE add, multiply, divide or square root (the core is built without fused
// multiply-add), so each lane of Lanes gives the bits of the same bond stepped alone as a double.
#pragma GCC diagnostic ignored "-Wpsabi"  // a baseline build passes Lanes in memory: internal functions only
typedef double Lanes __attribute__((vector_size(32)));
typedef long LaneMask __attribute__((vector_size(32)));
constexpr int kLanes = 4;

inline double sqrtOf(double x) noexcept { return std::sqrt(x); }
inline Lanes sqrtOf(Lanes x) noexcept {
#ifdef __AVX__
    return _mm256_sqrt_pd(x);
#else
    for (int l = 0; l < kLanes; ++l) x[l] = std::sqrt(x[l]);
    return x;
#endif
}
inline double maxOf(double a, double b) noexcept { return std::max(a, b); }
inline Lanes maxOf(Lanes a, Lanes b) noexcept {  // std::max's lane rule: a unless b > a
#ifdef __AVX__
    return _mm256_max_pd(b, a);
#else
    for (int l = 0; l < kLanes; ++l) a[l] = std::max(a[l], b[l]);
    return a;
#endif
}
inline double absOf(double x) noexcept { return std::abs(x); }
inline Lanes absOf(Lanes x) noexcept { return (Lanes)((LaneMask)x & ~(LaneMask{} + std::numeric_limits<long>::min())); }
inline bool anyLane(bool m) noexcept { return m; }
inline bool anyLane(LaneMask m) noexcept { return (m[0] | m[1] | m[2] | m[3]) != 0; }

// Rows r[0..3] of 4 doubles in, their columns out (and back: a transpose is its own inverse).
inline void loadColumns(const double* const r[4], Lanes out[4]) noexcept {
#ifdef __AVX__
    const __m256d a = _mm256_loadu_pd(r[0]), b = _mm256_loadu_pd(r[1]), c = _mm256_loadu_pd(r[2]), d = _mm256_loadu_pd(r[3]);
    const __m256d ab0 = _mm256_unpacklo_pd(a, b), ab1 = _mm256_unpackhi_pd(a, b);
    const __m256d cd0 = _mm256_unpacklo_pd(c, d), cd1 = _mm256_unpackhi_pd(c, d);
    out[0] = _mm256_permute2f128_pd(ab0, cd0, 0x20);
    out[1] = _mm256_permute2f128_pd(ab1, cd1, 0x20);
    out[2] = _mm256_permute2f128_pd(ab0, cd0, 0x31);
    out[3] = _mm256_permute2f128_pd(ab1, cd1, 0x31);
#else
    for (int j = 0; j < 4; ++j)
        for (int l = 0; l < kLanes; ++l) out[j][l] = r[l][j];
#endif
}
inline void storeColumns(const Lanes in[4], double* const r[4]) noexcept {
#ifdef __AVX__
    const __m256d ab0 = _mm256_unpacklo_pd(in[0], in[1]), ab1 = _mm256_unpackhi_pd(in[0], in[1]);
    const __m256d cd0 = _mm256_unpacklo_pd(in[2], in[3]), cd1 = _mm256_unpackhi_pd(in[2], in[3]);
    _mm256_storeu_pd(r[0], _mm256_permute2f128_pd(ab0, cd0, 0x20));
    _mm256_storeu_pd(r[1], _mm256_permute2f128_pd(ab1, cd1, 0x20));
    _mm256_storeu_pd(r[2], _mm256_permute2f128_pd(ab0, cd0, 0x31));
    _mm256_storeu_pd(r[3], _mm256_permute2f128_pd(ab1, cd1, 0x31));
#else
    for (int j = 0; j < 4; ++j)
        for (int l = 0; l < kLanes; ++l) r[l][j] = in[j][l];
#endif
}

// Step 2's twist, cos and sin of tau: Taylor for |tau| < 1e-4 (the dropped tau^4/24, tau^5/120 are
// below round-off), libm otherwise; lane by lane the same choice as for one bond.
inline void twistCosSin(double tau, double& ct, double& st) noexcept {
    if (std::abs(tau) < 1e-4) {
        const double t2 = tau * tau;
        ct = 1.0 - 0.5 * t2;
        st = tau * (1.0 - t2 / 6.0);
    } else {
        ct = std::cos(tau);
        st = std::sin(tau);
    }
}
inline void twistCosSin(Lanes tau, Lanes& ct, Lanes& st) noexcept {
    const Lanes t2 = tau * tau;
    ct = 1.0 - 0.5 * t2;
    st = tau * (1.0 - t2 / 6.0);
    for (int l = 0; l < kLanes; ++l)
        if (!(std::abs(tau[l]) < 1e-4)) {  // a fast spin: rare
            ct[l] = std::cos(tau[l]);
            st[l] = std::sin(tau[l]);
        }
}

template <class T>
inline T dot3(const T* a, const T* b) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
template <class T>
inline void cross3(const T* a, const T* b, T* c) noexcept {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

// Step 2, rule carried: smallest rotation e1 -> n (Rodrigues), twist by the mean spin, re-orthonormalise.
// Arithmetic regrouped for the hot loop, mathematically identical to docs/bond-algorithm.md step 2:
// the twist is applied before the transport (Rodrigues is linear: R(ct e2 + st e3) = ct R e2 + st R e3),
// and e2, a unit vector to round-off, is normalised by one Newton step of 1/sqrt (error O(eps^2)).
// Returns false, Q untouched, when lanes cannot take the step together (a frame to rebuild).
template <class T>
inline bool carryFrame(T* Q, const T* n, const T* wa, const T* wb, double dt) noexcept {
    const T c = Q[0] * n[0] + Q[1] * n[1] + Q[2] * n[2];
    if constexpr (std::is_same_v<T, double>) {
        if (!(1.0 + c > 1e-12)) {  // cannot happen (a bond never turns by pi in one step): rebuild
            initialFrame(Vec3{n[0], n[1], n[2]}, Q);
            return true;
        }
    } else if (anyLane(~(1.0 + c > 1e-12))) {
        return false;
    }
    const T tau = dt * (n[0] * (wa[0] + wb[0]) + n[1] * (wa[1] + wb[1]) + n[2] * (wa[2] + wb[2])) / 2.0;
    T ct, st;
    twistCosSin(tau, ct, st);
    const T v[3] = {ct * Q[3] + st * Q[6], ct * Q[4] + st * Q[7], ct * Q[5] + st * Q[8]};  // twisted e2, old frame
    T s[3], sxv[3];
    cross3(Q, n, s);
    const T sv = dot3(s, v) / (1.0 + c);
    cross3(s, v, sxv);
    T e2[3] = {c * v[0] + sxv[0] + s[0] * sv, c * v[1] + sxv[1] + s[1] * sv, c * v[2] + sxv[2] + s[2] * sv};
    const T en = dot3(e2, n);
    for (int i = 0; i < 3; ++i) e2[i] -= en * n[i];
    const T g = 1.5 - 0.5 * dot3(e2, e2);  // 1/|e2| to O(eps^2): |e2| = 1 + O(1e-16)
    for (int i = 0; i < 3; ++i) e2[i] *= g;
    T e3[3];
    cross3(n, e2, e3);
    for (int i = 0; i < 3; ++i) {
        Q[i] = n[i];
        Q[3 + i] = e2[i];
        Q[6 + i] = e3[i];
    }
    return true;
}

template <class T>
inline void toLocal(const T* Q, const T* v, double dt, T* out) noexcept {  // eqs 15-16
    out[0] = (Q[0] * v[0] + Q[1] * v[1] + Q[2] * v[2]) * dt;
    out[1] = (Q[3] * v[0] + Q[4] * v[1] + Q[5] * v[2]) * dt;
    out[2] = (Q[6] * v[0] + Q[7] * v[1] + Q[8] * v[2]) * dt;
}

template <class T>
inline void minusToGlobal(const T* Q, const T* f, T* out) noexcept {  // -Q^T f: reaction on the particle
    out[0] = -(Q[0] * f[0] + Q[3] * f[1] + Q[6] * f[2]);
    out[1] = -(Q[1] * f[0] + Q[4] * f[1] + Q[7] * f[2]);
    out[2] = -(Q[2] * f[0] + Q[5] * f[1] + Q[8] * f[2]);
}

// dF = K du with the sparse 12x12 of eq 3 (tbbm-equations.md), added to the totals (eq 24). The
// translations enter only as u_a - u_b, so the host passes that difference: du = [u_a - u_b, t_a, t_b].
template <class T>
inline void addStiffnessIncrement(const T* K, const T* du, T* F) noexcept {
    const T K1 = K[0], K2 = K[1], K3 = K[2], K4 = K[3], K5 = K[4], K6 = K[5];
    const T *u = du, *ta = du + 3, *tb = du + 6;
    const T fx = K1 * u[0];
    const T fy = K2 * u[1] + K3 * (ta[2] + tb[2]);
    const T fz = K2 * u[2] - K3 * (ta[1] + tb[1]);
    const T mx = K4 * (ta[0] - tb[0]);
    const T cy = -K3 * u[2];  // shear-bending coupling, plane x-z
    const T cz = K3 * u[1];   // shear-bending coupling, plane x-y
    F[0] += fx;  F[1] += fy;  F[2] += fz;
    F[3] += mx;
    F[4] += cy + K5 * ta[1] + K6 * tb[1];
    F[5] += cz + K5 * ta[2] + K6 * tb[2];
    F[6] -= fx;  F[7] -= fy;  F[8] -= fz;  // end b: equal and opposite forces
    F[9] -= mx;
    F[10] += cy + K6 * ta[1] + K5 * tb[1];
    F[11] += cz + K6 * ta[2] + K5 * tb[2];
}

// dF = K du for a bond with released end moments (ReleaseBits in `release`): axial and twist as in
// addStiffnessIncrement; a bending plane with one end rotation released has the condensed block of eq 3,
// Kr v v^T (docs/bond-algorithm.md "Released end moments"): with s = u + sigma L0 theta of the end that
// keeps its moment (u the transverse u_a - u_b; sigma = +1 about e3, -1 about e2), the transverse force
// on end a is Kr s, on end b -Kr s, the kept end's moment sigma Kr L0 s, the released one's 0; a plane
// released at both ends carries nothing.
inline void addReleasedStiffnessIncrement(const double K[6], double Kr, double L0, int release, const double du[9],
                                          double F[12]) noexcept {
    const double K1 = K[0], K2 = K[1], K3 = K[2], K4 = K[3], K5 = K[4], K6 = K[5];
    const double *u = du, *ta = du + 3, *tb = du + 6;
    const double fx = K1 * u[0];
    const double mx = K4 * (ta[0] - tb[0]);
    F[0] += fx;  F[3] += mx;
    F[6] -= fx;  F[9] -= mx;
    // plane c: transverse component t (local y about e3, z about e2), rotation r of each end, moment slot m
    struct Plane { int t, r, m, bit_a, bit_b; double sigma; };
    const Plane planes[2] = {{2, 1, 4, ReleaseAE2, ReleaseBE2, -1.0}, {1, 2, 5, ReleaseAE3, ReleaseBE3, 1.0}};
    for (const Plane& p : planes) {
        const bool rel_a = release & p.bit_a, rel_b = release & p.bit_b;
        const double sg = p.sigma;
        if (!rel_a && !rel_b) {  // intact plane: eq 3 as in addStiffnessIncrement
            const double f = K2 * u[p.t] + sg * K3 * (ta[p.r] + tb[p.r]);
            const double c = sg * K3 * u[p.t];
            F[p.t] += f;
            F[6 + p.t] -= f;
            F[p.m] += c + K5 * ta[p.r] + K6 * tb[p.r];
            F[6 + p.m] += c + K6 * ta[p.r] + K5 * tb[p.r];
        } else if (!(rel_a && rel_b)) {  // one end released: a propped cantilever's stiffness, Kr
            const double th = rel_b ? ta[p.r] : tb[p.r];  // the rotation of the end that keeps its moment
            const double f = Kr * (u[p.t] + sg * L0 * th);
            F[p.t] += f;
            F[6 + p.t] -= f;
            F[rel_b ? p.m : 6 + p.m] += sg * L0 * f;
        }
    }
}

// Step 5: failure mode of a bond whose stresses are st (0: holds). Strict: ties keep the earlier
// mode (tensile, compressive, shear).
inline int failureMode(const BondStresses& st, const double* S) noexcept {
    const double stresses[3] = {st.tensile, st.compressive, st.shear};
    int mode = NotFailed;
    double worst = -std::numeric_limits<double>::infinity();
    for (int m = 0; m < 3; ++m) {
        if (!(stresses[m] >= S[m])) continue;  // eqs 26-30; >= so a zero (clipped) strength carries nothing (bond-algorithm.md step 5)
        const double ratio = S[m] > 0 ? stresses[m] / S[m] : std::numeric_limits<double>::infinity();
        if (ratio > worst) {
            worst = ratio;
            mode = m + 1;
        }
    }
    return mode;
}

// A bond that is broken or was never initialised takes no part in a step.
inline bool active(const double* props) noexcept {
    return props[TimoshenkoBeamBond::kFailure] == NotFailed && props[TimoshenkoBeamBond::kLength0] > 0;
}

// Step 5 screen, without square roots or divisions: false only when no stress of eqs 26-30 can
// reach its strength. Multiplied by r A, the criteria read r F_n + 4 M >= S_T A r,
// -r F_n + 4 M >= S_C A r and 2 |M_x| + (4/3) r |F_s| >= S_S A r (solid circle: r^2 A / I = 4,
// r A / J = 2 / r); each side is compared squared, with a margin of 1e-9 that covers the round-off
// of those identities, so a bond near its strength always gets the exact check of failureMode.
// F: the local end forces, r and A of the section, S the strengths.
template <class T>
inline auto mayFail(const T* F, T r, T A, const T* S) noexcept {
    const T rA = r * A;
    const T M2 = maxOf(F[4] * F[4] + F[5] * F[5], F[10] * F[10] + F[11] * F[11]);
    const T bend2 = 16.0 * M2 * (1.0 + 1e-9);  // (4 M)^2, enlarged by the margin
    const T rFn = r * F[6];
    const T tT = S[0] * rA * (1.0 - 1e-9) - rFn, tC = S[1] * rA * (1.0 - 1e-9) + rFn;
    const T tS = S[2] * rA * (1.0 - 1e-9) - 2.0 * absOf(F[9]) * (1.0 + 1e-9);
    const T shear2 = (16.0 / 9.0) * r * r * (F[7] * F[7] + F[8] * F[8]) * (1.0 + 1e-9);
    return (tT <= 0.0) | (bend2 >= tT * tT) | (tC <= 0.0) | (bend2 >= tC * tC) | (tS <= 0.0) | (shear2 >= tS * tS);
}

// Step 5's exact check of a bond whose screen fired: the failure mode (0: holds); a failing bond keeps
// the stresses that broke it and its mode.
inline int checkFailure(double* props) noexcept {
    const BondStresses st = bondStresses(props);
    const int mode = failureMode(st, props + TimoshenkoBeamBond::kStrength);
    if (mode != NotFailed) {  // no force in the step it fails, nor ever again
        double* stress = props + TimoshenkoBeamBond::kStress;
        stress[0] = st.tensile; stress[1] = st.compressive; stress[2] = st.shear;
        props[TimoshenkoBeamBond::kFailure] = mode;
    }
    return mode;
}

// Steps 1-2: new axis and frame Q, and the mean of the frames before and after the step, in which
// step 3 reads the increments (not stored). Returns false, Q untouched, when lanes cannot take the
// step together (a zero length or a frame to rebuild in some lane).
template <class T>
inline bool updateAxisAndFrame(const T* xa, const T* wa, const T* xb, const T* wb, double dt, FrameRule rule, T* Q,
                               T* Qmean) noexcept {
    T Qold[9];
    for (int i = 0; i < 9; ++i) Qold[i] = Q[i];
    const T d[3] = {xb[0] - xa[0], xb[1] - xa[1], xb[2] - xa[2]};
    const T len = sqrtOf(dot3(d, d));
    T n[3];
    if constexpr (std::is_same_v<T, double>) {
        if (len > 0) {
            const double inv = 1.0 / len;
            for (int i = 0; i < 3; ++i) n[i] = d[i] * inv;
        } else {
            for (int i = 0; i < 3; ++i) n[i] = Q[i];
        }
        if (rule == FrameRule::Paper)
            initialFrame(Vec3{n[0], n[1], n[2]}, Q);  // eqs 21-23 every step
        else
            carryFrame(Q, n, wa, wb, dt);
    } else {
        if (anyLane(~(len > 0.0))) return false;
        const T inv = 1.0 / len;
        for (int i = 0; i < 3; ++i) n[i] = d[i] * inv;
        if (!carryFrame(Q, n, wa, wb, dt)) return false;
    }
    for (int i = 0; i < 9; ++i) Qmean[i] = 0.5 * (Qold[i] + Q[i]);
    return true;
}

// Steps 3-4 and 6 of a bond without hinges: increments read in the mean frame Qmean of steps 1-2
// (eqs 15-16; the velocities of n-1/2 belong there, so a rigid rotation gives no axial increment; the
// translations as Qmean (v_a - v_b) dt), dF = K du added to F (eqs 3, 24), and the reactions on the
// particles in the new frame Q; F_b = -F_a exactly, so -Q^T F_b = Q^T F_a and only end a's force is
// returned. out: force on a, torque on a, torque on b.
template <class T>
inline void loadIntactBond(const T* va, const T* wa, const T* vb, const T* wb, double dt, const T* Qmean, const T* Q,
                           T* F, const T* K, T* out) noexcept {
    T du[9];
    const T dv[3] = {va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]};
    toLocal(Qmean, dv, dt, du);
    toLocal(Qmean, wa, dt, du + 3);
    toLocal(Qmean, wb, dt, du + 6);
    addStiffnessIncrement(K, du, F);
    minusToGlobal(Q, F, out);
    minusToGlobal(Q, F + 3, out + 3);
    minusToGlobal(Q, F + 9, out + 6);
}

// Steps 3-6 of one bond in canonical order. Returns 0 for an intact bond (loads written), the
// failure mode if it fails now (loads zero, stresses of the step stored). A bond with hinges has its
// bending blocks condensed (step 4).
inline int loadBond(const double* va, const double* wa, const double* vb, const double* wb, double dt, bool breakable,
                    const double Qmean[9], double* props, BondLoads& out) noexcept {
    const double* Q = props + TimoshenkoBeamBond::kFrame;
    double* F = props + TimoshenkoBeamBond::kForceLocal;
    const double* K = props + TimoshenkoBeamBond::kStiffness;
    double reaction[9];
    if (props[TimoshenkoBeamBond::kRelease] == 0) {
        loadIntactBond(va, wa, vb, wb, dt, Qmean, Q, F, K, reaction);
    } else {  // a hinge: rare
        double du[9];
        const double dv[3] = {va[0] - vb[0], va[1] - vb[1], va[2] - vb[2]};
        toLocal(Qmean, dv, dt, du);
        toLocal(Qmean, wa, dt, du + 3);
        toLocal(Qmean, wb, dt, du + 6);
        addReleasedStiffnessIncrement(K, props[TimoshenkoBeamBond::kReleaseStiffness], props[TimoshenkoBeamBond::kLength0],
                                      static_cast<int>(props[TimoshenkoBeamBond::kRelease]), du, F);
        minusToGlobal(Q, F, reaction);
        minusToGlobal(Q, F + 3, reaction + 3);
        minusToGlobal(Q, F + 9, reaction + 6);
    }
    // Step 5: stresses and failure (eqs 26-30), only where a strength is finite: an unbreakable
    // scene skips the checks (hosts get stresses from bondStresses).
    const double* sec = props + TimoshenkoBeamBond::kSection;
    if (breakable && mayFail(F, sec[0], sec[1], props + TimoshenkoBeamBond::kStrength)) {
        const int mode = checkFailure(props);
        if (mode != NotFailed) {
            out = BondLoads{};
            return mode;
        }
    }
    for (int i = 0; i < 3; ++i) {
        out.force_a[i] = reaction[i];
        out.torque_a[i] = reaction[3 + i];
        out.torque_b[i] = reaction[6 + i];
    }
    return 0;
}

// Steps 1-6 of one bond in canonical order (a = smaller id). Returns -1 for a bond that takes no
// part (loads zero), else as loadBond.
inline int stepBond(const double* xa, const double* va, const double* wa, const double* xb, const double* vb,
                    const double* wb, double dt, FrameRule rule, bool breakable, double* props,
                    BondLoads& out) noexcept {
    if (!active(props)) {
        out = BondLoads{};
        return -1;
    }
    double Qmean[9];
    updateAxisAndFrame(xa, wa, xb, wb, dt, rule, props + TimoshenkoBeamBond::kFrame, Qmean);
    return loadBond(va, wa, vb, wb, dt, breakable, Qmean, props, out);
}

// Steps 1-6 of four active bonds without hinges at once (rule carried), each lane one bond: the
// templates above on Lanes. The per-step part of a bond's record (frame, forces, L0, K: doubles 0-27)
// and the bodies' states are read as rows of 4 doubles and transposed in registers. Writes the loads
// and the records of bonds k[0..3] and sets mode[l] to the failure mode of lane l (0: holds); returns
// false, nothing written, when the lanes cannot step together (the caller steps them one by one).
static_assert(TimoshenkoBeamBond::kFrame == 0 && TimoshenkoBeamBond::kForceLocal == 9 &&
                  TimoshenkoBeamBond::kLength0 == 21 && TimoshenkoBeamBond::kStiffness == 22 &&
                  TimoshenkoBeamBond::kSection == 29 && TimoshenkoBeamBond::kStrength == 33,
              "stepFourBonds reads the record as rows 0-27 (and 28-35 for the strength screen)");
static_assert(sizeof(BodyState) == 9 * sizeof(double) && sizeof(BondLoads) == 9 * sizeof(double), "9 doubles each");
inline bool stepFourBonds(const BodyState* bodies, const BondList& list, const std::size_t k[kLanes], double dt,
                          bool breakable, int mode[kLanes]) noexcept {
    double* props[kLanes];
    const double* a[kLanes];
    const double* b[kLanes];
    for (int l = 0; l < kLanes; ++l) {
        props[l] = list.props + k[l] * TimoshenkoBeamBond::kPropertySize;
        a[l] = bodies[list.end_a[k[l]]].position;  // position, velocity, angular velocity: 9 doubles
        b[l] = bodies[list.end_b[k[l]]].position;
    }
    auto rows = [](double* const* base, int offset, double* out[kLanes]) {
        for (int l = 0; l < kLanes; ++l) out[l] = base[l] + offset;
    };
    auto constRows = [](const double* const* base, int offset, const double* out[kLanes]) {
        for (int l = 0; l < kLanes; ++l) out[l] = base[l] + offset;
    };
    Lanes P[28];  // Q 0-8, F 9-20, L0 21, K 22-27
    Lanes A[9], B[9];  // x v w of end a, of end b
    for (int g = 0; g < 7; ++g) {
        const double* r[kLanes];
        constRows(props, 4 * g, r);
        loadColumns(r, P + 4 * g);
    }
    for (int g = 0; g < 2; ++g) {
        const double* r[kLanes];
        constRows(a, 4 * g, r);
        loadColumns(r, A + 4 * g);
        constRows(b, 4 * g, r);
        loadColumns(r, B + 4 * g);
    }
    for (int l = 0; l < kLanes; ++l) {
        A[8][l] = a[l][8];
        B[8][l] = b[l][8];
    }
    Lanes Qmean[9];
    if (!updateAxisAndFrame(A, A + 6, B, B + 6, dt, FrameRule::Carried, P, Qmean)) return false;
    Lanes out[9];  // force on a, torque on a, torque on b
    loadIntactBond(A + 3, A + 6, B + 3, B + 6, dt, Qmean, P, P + 9, P + 22, out);
    for (int g = 0; g < 6; ++g) {  // doubles 0-23: Q and F new, L0, K1, K2 written back as read
        double* r[kLanes];
        rows(props, 4 * g, r);
        storeColumns(P + 4 * g, r);
    }
    double* loads[kLanes];
    for (int l = 0; l < kLanes; ++l) loads[l] = list.loads[k[l]].force_a;
    for (int g = 0; g < 2; ++g) {
        double* r[kLanes];
        rows(loads, 4 * g, r);
        storeColumns(out + 4 * g, r);
    }
    for (int l = 0; l < kLanes; ++l) {
        loads[l][8] = out[8][l];
        mode[l] = NotFailed;
    }
    if (breakable) {
        Lanes S[8];  // failure 28, r 29, A 30, I 31, J 32, strengths 33-35
        for (int g = 0; g < 2; ++g) {
            const double* r[kLanes];
            constRows(props, 28 + 4 * g, r);
            loadColumns(r, S + 4 * g);
        }
        const LaneMask screen = mayFail(P + 9, S[1], S[2], S + 5);
        if (anyLane(screen))
            for (int l = 0; l < kLanes; ++l)
                if (screen[l] && (mode[l] = checkFailure(props[l])) != NotFailed) list.loads[k[l]] = BondLoads{};
    }
    return true;
}

}  // namespace

void releaseBondEnd(double* props, char end, int axis) {
    if (end != 'a' && end != 'b') throw ParameterError("end", std::string(1, end), "must be 'a' (the smaller id) or 'b'");
    if (axis != 2 && axis != 3) throw ParameterError("axis", double(axis), "must be 2 or 3 (local e2 or e3, a bending axis)");
    if (!active(props))
        throw std::invalid_argument("releaseBondEnd: the property block is no intact bond (never initialised or broken)");
    const int moment = TimoshenkoBeamBond::kForceLocal + (end == 'a' ? 3 : 9) + (axis - 1);
    if (props[moment] != 0)
        throw std::invalid_argument("releaseBondEnd: the bond carries a moment " + formatNumber(props[moment]) + " N m at end " +
                                    std::string(1, end) + " about e" + std::to_string(axis) +
                                    ": release an end before the bond is loaded");
    const double* K = props + TimoshenkoBeamBond::kStiffness;
    // K2 - K3^2/K5 of the condensed eq 3 in closed form, Kr = 12 k/(L0^2 (4 + Phi)), from the stored terms:
    // K5 - K6 = 2 k and K2 L0^2 (4 + Phi) = 12 K5 give Kr = K2 (K5 - K6)/(2 K5) (docs/bond-algorithm.md)
    props[TimoshenkoBeamBond::kReleaseStiffness] = K[1] * (K[4] - K[5]) / (2.0 * K[4]);
    const int bit = end == 'a' ? (axis == 2 ? ReleaseAE2 : ReleaseAE3) : (axis == 2 ? ReleaseBE2 : ReleaseBE3);
    props[TimoshenkoBeamBond::kRelease] = static_cast<double>(static_cast<int>(props[TimoshenkoBeamBond::kRelease]) | bit);
}

int bondBendingAxis(const double* props, const Vec3& axis) {
    const double n = norm(axis);
    const std::string text = "(" + formatNumber(axis[0]) + ", " + formatNumber(axis[1]) + ", " + formatNumber(axis[2]) + ")";
    if (!(n > 0) || !std::isfinite(n)) throw ParameterError("axis", text, "must be a non-zero, finite direction");
    const double* Q = props + TimoshenkoBeamBond::kFrame;
    for (int c = 2; c <= 3; ++c) {
        const double* e = Q + 3 * (c - 1);
        if (std::abs(std::abs((e[0] * axis[0] + e[1] * axis[1] + e[2] * axis[2]) / n) - 1.0) < 1e-9) return c;
    }
    throw ParameterError("axis", text,
                         "must be a bending axis of the bond, along its e2 (" + formatNumber(Q[3]) + ", " + formatNumber(Q[4]) + ", " +
                             formatNumber(Q[5]) + ") or e3 (" + formatNumber(Q[6]) + ", " + formatNumber(Q[7]) + ", " +
                             formatNumber(Q[8]) + ")");
}

BondStresses bondStresses(const double* props) noexcept {
    const double* F = props + TimoshenkoBeamBond::kForceLocal;
    const double* sec = props + TimoshenkoBeamBond::kSection;
    const double r = sec[0], A = sec[1], I = sec[2], J = sec[3];
    const double Fn = F[6];  // tension positive
    // the worst end has the larger bending moment (r/I > 0), so one square root
    const double Mmax2 = std::max(F[4] * F[4] + F[5] * F[5], F[10] * F[10] + F[11] * F[11]);
    const double axial = Fn / A, bending = r * std::sqrt(Mmax2) / I;
    BondStresses s;
    s.tensile = axial + bending;       // eqs 26-30: worst end
    s.compressive = -axial + bending;  // eqs 26-30
    // eqs 26-30: torsion + peak transverse shear (4/3 of the mean on a circle)
    s.shear = std::abs(F[9]) * r / J + (4.0 / 3.0) * std::sqrt(F[7] * F[7] + F[8] * F[8]) / A;
    return s;
}

ContactResult TimoshenkoBeamBond::calculateForce(const ElementData& a_in, const ElementData& b_in, double dt,
                                                 double* props) const noexcept {
    ContactResult out;
    const bool swapped = a_in.id > b_in.id;  // the algorithm runs in canonical order, a = smaller id
    const ElementData& a = swapped ? b_in : a_in;
    const ElementData& b = swapped ? a_in : b_in;
    BondLoads loads;
    const int res = stepBond(a.position.data(), a.velocity.data(), a.angular_velocity.data(), b.position.data(),
                             b.velocity.data(), b.angular_velocity.data(), dt, p_.frame_rule, breakable_, props, loads);
    out.failure = static_cast<int>(props[kFailure]);
    if (res < 0) return out;  // broken for good, or never initialised
    if (breakable_) {  // from the end forces of this step (those that broke it if it failed)
        const BondStresses st = bondStresses(props);
        out.sigma_tensile = st.tensile;
        out.sigma_compressive = st.compressive;
        out.tau_shear = st.shear;
    }
    if (res > 0) {
        out.failed_now = true;
        return out;
    }
    ElementForces fa, fb;
    for (int i = 0; i < 3; ++i) {
        fa.force[i] = loads.force_a[i];
        fa.torque[i] = loads.torque_a[i];
        fb.force[i] = -loads.force_a[i];
        fb.torque[i] = loads.torque_b[i];
    }
    out.element1 = swapped ? fb : fa;
    out.element2 = swapped ? fa : fb;
    // Step 7: energy.
    out.energy = bondEnergy(props + kForceLocal, props + kStiffness);
    out.intact = true;
    return out;
}

std::size_t TimoshenkoBeamBond::calculateForces(const BodyState* bodies, const BondList& list, std::size_t begin,
                                                std::size_t end, double dt, std::vector<std::size_t>* failed) const {
    // Active bonds without hinges go four at a time through stepFourBonds (the same arithmetic per
    // lane as stepBond's); the others, the last few and a group that cannot step together go one by
    // one through stepBond. Bonds are independent, so the order in which they are stepped changes no
    // bit; the failed indices are sorted at the end.
    std::size_t n_failed = 0;
    const std::size_t first_failed = failed ? failed->size() : 0;
    const FrameRule rule = p_.frame_rule;
    const bool breakable = breakable_;
    auto stepOne = [&](std::size_t k) {
        const BodyState& a = bodies[list.end_a[k]];
        const BodyState& b = bodies[list.end_b[k]];
        if (stepBond(a.position, a.velocity, a.angular_velocity, b.position, b.velocity, b.angular_velocity, dt, rule,
                     breakable, list.props + k * kPropertySize, list.loads[k]) > 0) {
            ++n_failed;
            if (failed) failed->push_back(k);
        }
    };
    std::size_t group[kLanes];
    int pending = 0;
    for (std::size_t k = begin; k < end; ++k) {
        const double* props = list.props + k * kPropertySize;
        if (!active(props)) {
            list.loads[k] = BondLoads{};
            continue;
        }
        if (rule != FrameRule::Carried || props[kRelease] != 0) {
            stepOne(k);
            continue;
        }
        group[pending++] = k;
        if (pending < kLanes) continue;
        pending = 0;
        int mode[kLanes];
        if (!stepFourBonds(bodies, list, group, dt, breakable, mode)) {
            for (std::size_t g : group) stepOne(g);
            continue;
        }
        for (int l = 0; l < kLanes; ++l)
            if (mode[l] != NotFailed) {
                ++n_failed;
                if (failed) failed->push_back(group[l]);
            }
    }
    for (int l = 0; l < pending; ++l) stepOne(group[l]);
    if (failed) std::sort(failed->begin() + std::ptrdiff_t(first_failed), failed->end());
    return n_failed;
}

// ---------------------------------------------------------------- deterministic accumulation

void BondIncidence::build(std::size_t n_bodies, const std::int32_t* end_a, const std::int32_t* end_b,
                          std::size_t n_bonds, const std::int32_t* sum_order) {
    start_.assign(n_bodies + 1, 0);
    for (std::size_t k = 0; k < n_bonds; ++k) {
        for (const std::int32_t e : {end_a[k], end_b[k]}) {
            if (e < 0 || std::size_t(e) >= n_bodies)
                throw std::out_of_range("BondIncidence: bond " + std::to_string(k) + " refers to body " +
                                        std::to_string(e) + " of " + std::to_string(n_bodies));
            ++start_[std::size_t(e) + 1];
        }
    }
    for (std::size_t i = 0; i < n_bodies; ++i) start_[i + 1] += start_[i];
    entry_.assign(std::size_t(start_[n_bodies]), 0);
    std::vector<std::int64_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t q = 0; q < n_bonds; ++q) {  // bonds in summation order: each body's list keeps it
        const std::size_t k = sum_order ? std::size_t(sum_order[q]) : q;
        if (k >= n_bonds) throw std::out_of_range("BondIncidence: sum_order[" + std::to_string(q) + "] = " + std::to_string(k));
        entry_[std::size_t(fill[std::size_t(end_a[k])]++)] = std::int32_t(2 * k);
        entry_[std::size_t(fill[std::size_t(end_b[k])]++)] = std::int32_t(2 * k + 1);
    }
}

namespace {

// The 21 low bits of x spread to every third bit (bit i to bit 3 i).
std::uint64_t spreadBits(std::uint64_t x) noexcept {
    x &= 0x1fffff;
    x = (x | x << 32) & 0x001f00000000ffffULL;
    x = (x | x << 16) & 0x001f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

}  // namespace

std::vector<std::int32_t> spatialBondOrder(const double* positions, std::size_t n_bodies, const std::int32_t* end_a,
                                           const std::int32_t* end_b, std::size_t n_bonds) {
    std::vector<std::int32_t> order(n_bonds);
    for (std::size_t k = 0; k < n_bonds; ++k) order[k] = std::int32_t(k);
    if (n_bonds < 2 || n_bodies == 0) return order;
    // the bonded bodies' box, cut into 2^21 cells per axis
    std::vector<unsigned char> bonded(n_bodies, 0);
    for (std::size_t k = 0; k < n_bonds; ++k)
        for (const std::int32_t e : {end_a[k], end_b[k]}) {
            if (e < 0 || std::size_t(e) >= n_bodies)
                throw std::out_of_range("spatialBondOrder: bond " + std::to_string(k) + " refers to body " +
                                        std::to_string(e) + " of " + std::to_string(n_bodies));
            bonded[std::size_t(e)] = 1;
        }
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (std::size_t i = 0; i < n_bodies; ++i)
        if (bonded[i])
            for (int c = 0; c < 3; ++c) {
                lo[c] = std::min(lo[c], positions[3 * i + c]);
                hi[c] = std::max(hi[c], positions[3 * i + c]);
            }
    const double span = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    const double cells = double((1 << 21) - 1), scale = span > 0 && std::isfinite(span) ? cells / span : 0.0;
    std::vector<std::pair<std::uint64_t, std::int32_t>> code;  // (Morton code, body)
    for (std::size_t i = 0; i < n_bodies; ++i) {
        if (!bonded[i]) continue;
        std::uint64_t m = 0;
        for (int c = 0; c < 3; ++c) {
            const double x = (positions[3 * i + c] - lo[c]) * scale;  // NaN or out of range: cell 0 or the last
            const std::uint64_t cell = x > 0 ? std::uint64_t(std::min(x, cells)) : 0;
            m |= spreadBits(cell) << c;
        }
        code.emplace_back(m, std::int32_t(i));
    }
    std::sort(code.begin(), code.end());
    std::vector<std::int32_t> rank(n_bodies, 0);
    for (std::size_t r = 0; r < code.size(); ++r) rank[std::size_t(code[r].second)] = std::int32_t(r);
    auto key = [&](std::int32_t k) {
        const std::int32_t ra = rank[std::size_t(end_a[k])], rb = rank[std::size_t(end_b[k])];
        return std::make_pair(std::min(ra, rb), std::max(ra, rb));
    };
    std::sort(order.begin(), order.end(), [&](std::int32_t x, std::int32_t y) {
        const auto kx = key(x), ky = key(y);
        return kx != ky ? kx < ky : x < y;
    });
    return order;
}

void BondIncidence::sumLoads(const BondLoads* loads, std::size_t first, std::size_t last, double* force,
                             double* torque) const noexcept {
    for (std::size_t i = first; i < last; ++i) {
        double f[3] = {0, 0, 0}, t[3] = {0, 0, 0};
        for (std::int64_t e = start_[i]; e < start_[i + 1]; ++e) {
            const std::int32_t code = entry_[std::size_t(e)];
            const BondLoads& L = loads[code >> 1];
            if (code & 1) {  // end b: the opposite force, its own torque
                for (int c = 0; c < 3; ++c) { f[c] -= L.force_a[c]; t[c] += L.torque_b[c]; }
            } else {
                for (int c = 0; c < 3; ++c) { f[c] += L.force_a[c]; t[c] += L.torque_a[c]; }
            }
        }
        for (int c = 0; c < 3; ++c) { force[3 * i + c] = f[c]; torque[3 * i + c] = t[c]; }
    }
}

long BondIncidence::find(std::int32_t a, std::int32_t b, const std::int32_t* end_a,
                         const std::int32_t* end_b) const noexcept {
    if (a < 0 || b < 0 || std::size_t(a) >= bodies() || std::size_t(b) >= bodies()) return -1;
    for (std::int64_t e = start_[std::size_t(a)]; e < start_[std::size_t(a) + 1]; ++e) {
        const std::int32_t code = entry_[std::size_t(e)];
        const std::size_t k = std::size_t(code >> 1);
        const std::int32_t other = (code & 1) ? end_a[k] : end_b[k];
        if (other == b) return long(k);
    }
    return -1;
}

}  // namespace tbbm
