// Tests of the TBBM core against closed forms. Plain C++ (no framework): each test case counts
// as passed when all its checks hold; the last line reads "<n> passed, <m> failed".
//
// Tolerances: "exact" checks of a linear element evaluated in floating point use 1e-12 relative
// (a handful of operations on doubles: ~1e-15 accumulated rounding, three orders of margin).
// Iterative or accumulated quantities state their own bounds where they are used.
#include <algorithm>
#include <cmath>
#include <random>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "tbbm/tbbm.hpp"

using namespace tbbm;

// ------------------------------------------------------------------ mini framework

static int g_fail = 0;

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            ++g_fail;                                                            \
            std::printf("    FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);     \
        }                                                                        \
    } while (0)

static bool closeRel(double a, double b, double rel, double abs_tol = 0.0) {
    return std::abs(a - b) <= std::max(abs_tol, rel * std::max(std::abs(a), std::abs(b)));
}

#define CHECK_CLOSE(a, b, rel, abs_tol)                                                              \
    do {                                                                                             \
        const double va_ = (a), vb_ = (b);                                                           \
        if (!closeRel(va_, vb_, (rel), (abs_tol))) {                                                 \
            ++g_fail;                                                                                \
            std::printf("    FAIL %s:%d: %s = %.17g vs %s = %.17g\n", __FILE__, __LINE__, #a, va_, #b, vb_); \
        }                                                                                            \
    } while (0)

#define CHECK_THROWS(type, stmt)                   \
    do {                                           \
        bool thrown_ = false;                      \
        try {                                      \
            stmt;                                  \
        } catch (const type&) {                    \
            thrown_ = true;                        \
        }                                          \
        if (!thrown_) {                            \
            ++g_fail;                              \
            std::printf("    FAIL %s:%d: %s did not throw %s\n", __FILE__, __LINE__, #stmt, #type); \
        }                                          \
    } while (0)

// ------------------------------------------------------------------ small linear algebra

using Mat = std::vector<double>;  // row-major, square

static Vec3 vadd(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
static Vec3 vsub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
static Vec3 vscale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
static double vdot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static Vec3 vcross(const Vec3& a, const Vec3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
static double vnorm(const Vec3& a) { return std::sqrt(vdot(a, a)); }
static Vec3 vunit(const Vec3& a) { return vscale(a, 1.0 / vnorm(a)); }
// Rotation of v about the unit axis k by angle t.
static Vec3 rotate(const Vec3& v, const Vec3& k, double t) {
    return vadd(vadd(vscale(v, std::cos(t)), vscale(vcross(k, v), std::sin(t))), vscale(k, vdot(k, v) * (1 - std::cos(t))));
}

// Eigenvalues of a symmetric matrix, cyclic Jacobi (converges quadratically; 100 sweeps is ample).
static std::vector<double> eigenvaluesSymmetric(Mat A, int n) {
    for (int sweep = 0; sweep < 100; ++sweep) {
        double off = 0, diag = 0;
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) (i == j ? diag : off) += A[i * n + j] * A[i * n + j];
        if (off <= 1e-32 * diag) break;
        for (int p = 0; p < n; ++p)
            for (int q = p + 1; q < n; ++q) {
                const double apq = A[p * n + q];
                if (apq == 0) continue;
                const double theta = (A[q * n + q] - A[p * n + p]) / (2 * apq);
                const double t = (theta >= 0 ? 1 : -1) / (std::abs(theta) + std::sqrt(theta * theta + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < n; ++k) {  // columns p, q
                    const double akp = A[k * n + p], akq = A[k * n + q];
                    A[k * n + p] = c * akp - s * akq;
                    A[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; ++k) {  // rows p, q
                    const double apk = A[p * n + k], aqk = A[q * n + k];
                    A[p * n + k] = c * apk - s * aqk;
                    A[q * n + k] = s * apk + c * aqk;
                }
            }
    }
    std::vector<double> ev(n);
    for (int i = 0; i < n; ++i) ev[i] = A[i * n + i];
    std::sort(ev.begin(), ev.end());
    return ev;
}

// Solve A x = b by Gaussian elimination with partial pivoting.
static std::vector<double> solve(Mat A, std::vector<double> b, int n) {
    for (int c = 0; c < n; ++c) {
        int p = c;
        for (int r = c + 1; r < n; ++r)
            if (std::abs(A[r * n + c]) > std::abs(A[p * n + c])) p = r;
        for (int k = 0; k < n; ++k) std::swap(A[c * n + k], A[p * n + k]);
        std::swap(b[c], b[p]);
        for (int r = c + 1; r < n; ++r) {
            const double f = A[r * n + c] / A[c * n + c];
            for (int k = c; k < n; ++k) A[r * n + k] -= f * A[c * n + k];
            b[r] -= f * b[c];
        }
    }
    std::vector<double> x(n);
    for (int r = n - 1; r >= 0; --r) {
        double s = b[r];
        for (int k = r + 1; k < n; ++k) s -= A[r * n + k] * x[k];
        x[r] = s / A[r * n + r];
    }
    return x;
}

// The 12x12 of tbbm-equations.md typed out as printed (independent of the core's sparse product).
static Mat tableK(const double* K) {
    const double K1 = K[0], K2 = K[1], K3 = K[2], K4 = K[3], K5 = K[4], K6 = K[5];
    const double rows[12][12] = {
        {K1, 0, 0, 0, 0, 0, -K1, 0, 0, 0, 0, 0},
        {0, K2, 0, 0, 0, K3, 0, -K2, 0, 0, 0, K3},
        {0, 0, K2, 0, -K3, 0, 0, 0, -K2, 0, -K3, 0},
        {0, 0, 0, K4, 0, 0, 0, 0, 0, -K4, 0, 0},
        {0, 0, -K3, 0, K5, 0, 0, 0, K3, 0, K6, 0},
        {0, K3, 0, 0, 0, K5, 0, -K3, 0, 0, 0, K6},
        {-K1, 0, 0, 0, 0, 0, K1, 0, 0, 0, 0, 0},
        {0, -K2, 0, 0, 0, -K3, 0, K2, 0, 0, 0, -K3},
        {0, 0, -K2, 0, K3, 0, 0, 0, K2, 0, K3, 0},
        {0, 0, 0, -K4, 0, 0, 0, 0, 0, K4, 0, 0},
        {0, 0, -K3, 0, K6, 0, 0, 0, K3, 0, K5, 0},
        {0, K3, 0, 0, 0, K6, 0, -K3, 0, 0, 0, K5},
    };
    Mat M(144);
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) M[i * 12 + j] = rows[i][j];
    return M;
}

// Deterministic pseudo-random numbers in [-1, 1).
struct Rng {
    std::uint64_t s = 88172645463325252ULL;
    double operator()() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        return (static_cast<double>(s >> 11) / 9007199254740992.0) * 2 - 1;
    }
    Vec3 vec() { return {(*this)(), (*this)(), (*this)()}; }
};

// ------------------------------------------------------------------ fixtures

using Props = std::vector<double>;
constexpr int kF = TimoshenkoBeamBond::kForceLocal;

static BondParameters concreteLike(FrameRule rule = FrameRule::Carried) {
    BondParameters p{30e9, 0.2};
    p.contact_radius_multiplier = 1.1;
    p.frame_rule = rule;
    return p;
}

static ElementData element(long id, const Vec3& x, double r) {
    ElementData e;
    e.id = id;
    e.position = x;
    e.radius = r;
    return e;
}

static TimoshenkoBeamBond model(const BondParameters& p) {
    TimoshenkoBeamBond m;
    m.setup(p);
    m.starting();
    return m;
}

static Vec3 frameRow(const Props& pr, int row) {
    const double* Q = pr.data() + TimoshenkoBeamBond::kFrame + 3 * row;
    return {Q[0], Q[1], Q[2]};
}

// Global vector of the local components l (Q^T l).
static Vec3 toGlobal(const Props& pr, const Vec3& l) {
    return vadd(vadd(vscale(frameRow(pr, 0), l[0]), vscale(frameRow(pr, 1), l[1])), vscale(frameRow(pr, 2), l[2]));
}

// Column j of the core's K: one calculateForce from creation with a unit local increment in DOF j;
// `releases` (end, local axis) are released right after creation.
static Mat extractK(const TimoshenkoBeamBond& m, const ElementData& a0, const ElementData& b0,
                    const std::vector<std::pair<char, int>>& releases = {}) {
    Mat K(144);
    for (int j = 0; j < 12; ++j) {
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a0, b0, pr.data());
        for (const auto& [end, axis] : releases) releaseBondEnd(pr.data(), end, axis);
        ElementData a = a0, b = b0;
        Vec3 l{0, 0, 0};
        l[j % 3] = 1.0;
        const Vec3 g = toGlobal(pr, l);
        Vec3* targets[4] = {&a.velocity, &a.angular_velocity, &b.velocity, &b.angular_velocity};
        *targets[j / 3] = g;
        m.calculateForce(a, b, 1.0, pr.data());
        for (int i = 0; i < 12; ++i) K[i * 12 + j] = pr[kF + i];
    }
    return K;
}

// ------------------------------------------------------------------ tests

static void testStiffnessMatrix() {
    // Given a bond in a general direction with a moderate shear parameter Phi ~ 1.8,
    const TimoshenkoBeamBond m = model(concreteLike());
    const Vec3 dir = vunit({1, 2, 3});
    const ElementData a = element(3, {0.1, -0.2, 0.3}, 1e-3), b = element(8, vadd({0.1, -0.2, 0.3}, vscale(dir, 2.1e-3)), 1e-3);
    Props pr(TimoshenkoBeamBond::propertySize());
    m.initialiseBond(a, b, pr.data());
    const double* Kt = pr.data() + TimoshenkoBeamBond::kStiffness;
    // the stored terms are those of eqs 3-14 for r = min radius, L0 = 2.1 mm,
    const double r = 1e-3, L = 2.1e-3, E = 30e9, G = E / 2.4, A = M_PI * r * r, I = M_PI * std::pow(r, 4) / 4;
    const double Phi = 12 * E * I * (10.0 / 9.0) / (G * A * L * L), k = E * I / L;
    CHECK_CLOSE(Phi, (20.0 / 3.0) * 1.2 * r * r / (L * L), 1e-12, 0);  // tbbm-equations.md identity
    CHECK_CLOSE(Kt[0], E * A / L, 1e-12, 0);
    CHECK_CLOSE(Kt[1], 12 * k / (L * L * (1 + Phi)), 1e-12, 0);
    CHECK_CLOSE(Kt[2], 6 * k / (L * (1 + Phi)), 1e-12, 0);
    CHECK_CLOSE(Kt[3], G * M_PI * std::pow(r, 4) / 2 / L, 1e-12, 0);
    CHECK_CLOSE(Kt[4], k * (4 + Phi) / (1 + Phi), 1e-12, 0);
    CHECK_CLOSE(Kt[5], k * (2 - Phi) / (1 + Phi), 1e-12, 0);
    // when K is read back column by column through calculateForce,
    const Mat K = extractK(m, a, b);
    const Mat T = tableK(Kt);
    double kmax = 0;
    for (double v : T) kmax = std::max(kmax, std::abs(v));
    // then it is the printed matrix (up to the rounding of Q Q^T e_j ~ 1e-16), symmetric,
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) {
            CHECK_CLOSE(K[i * 12 + j], T[i * 12 + j], 0, 1e-12 * kmax);
            CHECK_CLOSE(K[i * 12 + j], K[j * 12 + i], 0, 1e-12 * kmax);
        }
    // and has exactly six zero eigenvalues. Rotations are measured as L0 theta (congruence with
    // diag(1, 1/L0) keeps the null space) so all entries are N/m; zero means |lambda| <= 1e-12 lambda_max (Jacobi's rounding is
    // ~1e-15 lambda_max), non-zero means >= 1e-3 lambda_max (the smallest is ~K4/L0^2 ~ 0.07 K1).
    Mat S = K;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) S[i * 12 + j] *= ((i / 3) % 2 ? 1 / L : 1) * ((j / 3) % 2 ? 1 / L : 1);
    const std::vector<double> ev = eigenvaluesSymmetric(S, 12);
    const double lmax = ev.back();
    int zeros = 0, positives = 0;
    for (double l : ev) {
        if (std::abs(l) <= 1e-12 * lmax) ++zeros;
        if (l >= 1e-3 * lmax) ++positives;
    }
    CHECK(zeros == 6);
    CHECK(positives == 6);
}

// Static condensation of DOF k, as tbbm.reference.bond.release_end_moments writes it: K - K[:, k] K[k, :] / K[k, k],
// row and column k zero (a numerical reference for the core's closed form).
static Mat condense(Mat K, int k) {
    const double kk = K[k * 12 + k];
    Mat C(144);
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) C[i * 12 + j] = (i == k || j == k) ? 0.0 : K[i * 12 + j] - K[i * 12 + k] * K[k * 12 + j] / kk;
    return C;
}

static void testReleasedEndMoments() {
    // Tolerance 1e-12 (of the largest entry, or relative): the closed form Kr v v^T and the numerical
    // condensation are a handful of operations apart (K2 - K3^2/K5 loses at most 2 bits: 3/(4 + Phi) <= 3/4).
    BondParameters p{200e9, 0.3};
    p.radius = 0.1;
    const TimoshenkoBeamBond m = model(p);
    const double E = 200e9, G = E / 2.6, r = 0.1, A = M_PI * r * r, I = M_PI * std::pow(r, 4) / 4, fs = 10.0 / 9.0;
    for (const double L : {3.0, 0.3}) {  // Phi = 0.0096 (slender) and 0.96 (deep)
        const double Phi = 12 * E * I * fs / (G * A * L * L);
        const Vec3 dir = vunit({1, 2, 3});
        const ElementData a = element(2, {0.1, -0.2, 0.3}, 0.5), b = element(5, vadd({0.1, -0.2, 0.3}, vscale(dir, L)), 0.5);
        // Given each release alone and two pairs (two planes; both ends of one plane: a mechanism in it),
        const std::vector<std::vector<std::pair<char, int>>> cases = {
            {{'a', 2}}, {{'a', 3}}, {{'b', 2}}, {{'b', 3}}, {{'a', 2}, {'b', 3}}, {{'a', 3}, {'b', 3}}};
        for (const auto& rel : cases) {
            // when K is read back through calculateForce,
            Props pr(TimoshenkoBeamBond::propertySize());
            m.initialiseBond(a, b, pr.data());
            const Mat K = extractK(m, a, b, rel);
            // then it is the printed matrix (eq 3) condensed numerically for each released end rotation,
            Mat T = tableK(pr.data() + TimoshenkoBeamBond::kStiffness);
            double kmax = 0;
            for (double v : T) kmax = std::max(kmax, std::abs(v));
            for (const auto& [end, axis] : rel) T = condense(T, (end == 'a' ? 3 : 9) + axis - 1);
            for (int i = 0; i < 12; ++i)
                for (int j = 0; j < 12; ++j) CHECK_CLOSE(K[i * 12 + j], T[i * 12 + j], 0, 1e-12 * kmax);
            // and a released moment stays zero under any increment (its row is empty), the loads balanced.
            Rng rng;
            m.initialiseBond(a, b, pr.data());
            for (const auto& [end, axis] : rel) releaseBondEnd(pr.data(), end, axis);
            ElementData aa = a, bb = b;
            aa.velocity = rng.vec(); bb.velocity = rng.vec(); aa.angular_velocity = rng.vec(); bb.angular_velocity = rng.vec();
            const ContactResult res = m.calculateForce(aa, bb, 1e-6, pr.data());
            const double* F = pr.data() + kF;
            for (const auto& [end, axis] : rel) CHECK(F[(end == 'a' ? 3 : 9) + axis - 1] == 0.0);
            double scale = 0;
            for (int i = 0; i < 12; ++i) scale = std::max(scale, std::abs(F[i]) * ((i / 3) % 2 ? 1.0 : L));
            CHECK_CLOSE(F[4] + F[10] - L * F[8], 0.0, 0, 1e-12 * scale);
            CHECK_CLOSE(F[5] + F[11] + L * F[7], 0.0, 0, 1e-12 * scale);
            const Vec3 d = vsub(bb.position, aa.position);
            const Vec3 mom = vadd(vadd(res.element1.torque, res.element2.torque), vcross(d, res.element2.force));
            for (int c = 0; c < 3; ++c) CHECK_CLOSE(mom[c], 0.0, 0, 1e-12 * scale);
        }
        // A propped cantilever of one bond: end a clamped, end b released about e3 and pushed along e2 by
        // delta (dt = 1 s, one step from creation), turning about e3 as it likes: the tip stiffness is
        // 3 E I/L^3 (1 + Phi/4)^-1 (Timoshenko's cantilever, rotation free), no moment at the pin, and the
        // energy U(F) of step 7 is the stiffness's K delta^2/2 (the released moment's complementary energy is zero).
        for (const int axis : {2, 3}) {
            Props pr(TimoshenkoBeamBond::propertySize());
            m.initialiseBond(a, b, pr.data());
            releaseBondEnd(pr.data(), 'b', axis);
            const double delta = 1e-6;
            ElementData bb = b;
            const int t = axis == 3 ? 1 : 2;  // the transverse direction bent about the released axis: e2 about e3, e3 about e2
            bb.velocity = vscale(frameRow(pr, t), delta);
            bb.angular_velocity = vscale(frameRow(pr, axis - 1), 0.37 * delta / L);
            const ContactResult res = m.calculateForce(a, bb, 1.0, pr.data());
            const double kTip = 3 * E * I / (L * L * L) / (1 + Phi / 4);
            CHECK_CLOSE(-vdot(res.element2.force, frameRow(pr, t)) / delta, kTip, 1e-12, 0);
            CHECK_CLOSE(pr[TimoshenkoBeamBond::kReleaseStiffness], kTip, 1e-12, 0);
            const double* F = pr.data() + kF;
            CHECK(std::abs(F[9 + axis - 1]) <= 1e-15 * L * kTip * delta);
            CHECK_CLOSE(std::abs(F[3 + axis - 1]), L * kTip * delta, 1e-12, 0);  // the clamp's moment P L
            for (int c = 0; c < 3; ++c) CHECK(F[c] + F[6 + c] == 0.0);
            CHECK_CLOSE(res.energy.total, 0.5 * kTip * delta * delta, 1e-12, 0);
        }
    }
    // The batch kernel and the single call share the law: the same bits for a released bond beside an intact one.
    {
        const TimoshenkoBeamBond mc = model(concreteLike());
        Rng rng;
        std::vector<BodyState> bodies(3);
        std::vector<ElementData> el(3);
        for (int i = 0; i < 3; ++i) {
            el[i] = element(i, vscale(rng.vec(), 1e-3), 1e-3);
            el[i].position = vadd(el[i].position, {2.1e-3 * i, 0, 0});
        }
        const std::int32_t ea[2] = {0, 1}, eb[2] = {1, 2};
        Props single(2 * TimoshenkoBeamBond::propertySize()), batch;
        for (int k = 0; k < 2; ++k) mc.initialiseBond(el[ea[k]], el[eb[k]], single.data() + k * TimoshenkoBeamBond::kPropertySize);
        releaseBondEnd(single.data(), 'b', 3);
        releaseBondEnd(single.data(), 'a', 2);
        batch = single;
        std::vector<BondLoads> loads(2);
        BondList list{ea, eb, batch.data(), loads.data()};
        for (int step = 0; step < 20; ++step) {
            for (int i = 0; i < 3; ++i) {
                el[i].velocity = vscale(rng.vec(), 1e-2);
                el[i].angular_velocity = vscale(rng.vec(), 10.0);
                el[i].position = vadd(el[i].position, vscale(el[i].velocity, 1e-7));
                for (int c = 0; c < 3; ++c) {
                    bodies[i].position[c] = el[i].position[c];
                    bodies[i].velocity[c] = el[i].velocity[c];
                    bodies[i].angular_velocity[c] = el[i].angular_velocity[c];
                }
            }
            for (int k = 0; k < 2; ++k) mc.calculateForce(el[ea[k]], el[eb[k]], 1e-7, single.data() + k * TimoshenkoBeamBond::kPropertySize);
            mc.calculateForces(bodies.data(), list, 0, 2, 1e-7);
        }
        CHECK(std::memcmp(single.data(), batch.data(), single.size() * sizeof(double)) == 0);
        CHECK(single[kF + 11] == 0.0 && single[kF + 4] == 0.0 && single[kF + 10] != 0.0);
    }
    // Bad input names the argument; a loaded end cannot be released; the bending axis of a global direction.
    {
        Props pr(TimoshenkoBeamBond::propertySize());
        CHECK_THROWS(std::invalid_argument, releaseBondEnd(pr.data(), 'a', 2));  // never initialised
        m.initialiseBond(element(1, {0, 0, 0}, 0.5), element(2, {1, 0, 0}, 0.5), pr.data());
        auto key = [&](auto fn) {
            try {
                fn();
            } catch (const ParameterError& e) {
                return e.key() + " = " + e.value();
            }
            return std::string("no error");
        };
        CHECK(key([&] { releaseBondEnd(pr.data(), 'c', 2); }) == "end = c");
        CHECK(key([&] { releaseBondEnd(pr.data(), 'b', 1); }) == "axis = 1");
        CHECK(key([&] { bondBendingAxis(pr.data(), {1, 0, 0}); }) == "axis = (1, 0, 0)");
        CHECK(key([&] { bondBendingAxis(pr.data(), {0, 0, 0}); }) == "axis = (0, 0, 0)");
        CHECK(bondBendingAxis(pr.data(), {0, -2, 0}) == 2 && bondBendingAxis(pr.data(), {0, 0, 1}) == 3);  // e2 = Z x e1 = y
        pr[kF + 10] = 1.0;
        CHECK_THROWS(std::invalid_argument, releaseBondEnd(pr.data(), 'b', 2));
        releaseBondEnd(pr.data(), 'b', 3);
        releaseBondEnd(pr.data(), 'b', 3);  // again: no change
        CHECK(pr[TimoshenkoBeamBond::kRelease] == ReleaseBE3);
    }
}

static void testEquilibrium() {
    // Given random increments from the stress-free state in random directions,
    const TimoshenkoBeamBond m = model(concreteLike());
    Rng rng;
    for (int trial = 0; trial < 20; ++trial) {
        const Vec3 dir = vunit(rng.vec());
        const double L = 2e-3;
        ElementData a = element(1, rng.vec(), 1e-3), b = element(2, {0, 0, 0}, 1.2e-3);
        b.position = vadd(a.position, vscale(dir, L));
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        const double dt = 1e-7;
        a.velocity = vscale(rng.vec(), 1e-2);
        b.velocity = vscale(rng.vec(), 1e-2);
        a.angular_velocity = vscale(rng.vec(), 10.0);
        b.angular_velocity = vscale(rng.vec(), 10.0);
        const ContactResult res = m.calculateForce(a, b, dt, pr.data());
        const double* F = pr.data() + kF;
        double fmax = 0, mmax = 0;
        for (int i = 0; i < 12; ++i) ((i / 3) % 2 ? mmax : fmax) = std::max((i / 3) % 2 ? mmax : fmax, std::abs(F[i]));
        const double scale = mmax + L * fmax;
        // end forces sum to zero (exactly, by construction of F_b = -F_a),
        for (int c = 0; c < 3; ++c) CHECK(F[c] + F[6 + c] == 0.0);
        // moments balance about end a in the local frame: M_a + M_b + L0 e1 x F_b = 0,
        CHECK_CLOSE(F[3] + F[9], 0.0, 0, 1e-12 * scale);
        CHECK_CLOSE(F[4] + F[10] - L * F[8], 0.0, 0, 1e-12 * scale);
        CHECK_CLOSE(F[5] + F[11] + L * F[7], 0.0, 0, 1e-12 * scale);
        // and the particles see a balanced load in the global frame.
        const Vec3 d = vsub(b.position, a.position);
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(res.element1.force[c] + res.element2.force[c], 0.0, 0, 1e-14 * fmax);
            const Vec3 mom = vadd(vadd(res.element1.torque, res.element2.torque), vcross(d, res.element2.force));
            CHECK_CLOSE(mom[c], 0.0, 0, 1e-12 * scale);
            CHECK(res.element1.dissipative_force[c] == 0 && res.element2.dissipative_torque[c] == 0);
        }
        CHECK(res.intact && !res.failed_now && res.failure == 0);
    }
}

static void testAxial() {
    // Given a bond along a general direction, for both frame rules,
    for (FrameRule rule : {FrameRule::Carried, FrameRule::Paper}) {
        const TimoshenkoBeamBond m = model(concreteLike(rule));
        const Vec3 dir = vunit({-0.3, 0.8, 0.2});
        const double L0 = 2.2e-3, r = 1e-3, E = 30e9, A = M_PI * r * r;
        for (double dL : {1e-7, -2e-7}) {
            ElementData a = element(5, {1, 2, 3}, 1.1e-3), b = element(9, vadd({1, 2, 3}, vscale(dir, L0)), 1e-3);
            Props pr(TimoshenkoBeamBond::propertySize());
            m.initialiseBond(a, b, pr.data());
            // when b moves away along the axis by dL in one step,
            const double dt = 1e-6;
            b.velocity = vscale(dir, dL / dt);
            b.position = vadd(b.position, vscale(dir, dL));
            const ContactResult res = m.calculateForce(a, b, dt, pr.data());
            // then F_bx = E A / L0 dL (eqs 3-10), tension positive, and the particles are pulled together.
            const double Fx = E * A / L0 * dL;
            CHECK_CLOSE(pr[kF + 6], Fx, 1e-9, 0);  // 1e-9: dL is recovered from v dt (one rounding ~1e-16 relative), positions carry 1e-16 m noise on 1e-7 m
            CHECK_CLOSE(pr[kF + 0], -Fx, 1e-9, 0);
            for (int c = 0; c < 3; ++c) {
                CHECK_CLOSE(res.element2.force[c], -Fx * dir[c], 1e-9, 1e-12 * std::abs(Fx));
                CHECK_CLOSE(res.element1.force[c], Fx * dir[c], 1e-9, 1e-12 * std::abs(Fx));
            }
            // (unbreakable model: the step skips the stresses, the host reads them from the state)
            CHECK(std::isnan(res.sigma_tensile) && std::isnan(res.tau_shear));
            CHECK_CLOSE(bondStresses(pr.data()).tensile, Fx / A, 1e-9, 0);
            CHECK_CLOSE(bondStresses(pr.data()).compressive, -Fx / A, 1e-9, 0);
            CHECK_CLOSE(res.energy.axial, 0.5 * E * A / L0 * dL * dL, 1e-9, 0);
            CHECK_CLOSE(res.energy.total, res.energy.axial, 1e-12, 0);
        }
    }
}

static void testTwist() {
    for (FrameRule rule : {FrameRule::Carried, FrameRule::Paper}) {
        // Given a bond along a general direction,
        const TimoshenkoBeamBond m = model(concreteLike(rule));
        const Vec3 dir = vunit({0.5, -0.1, 0.7});
        const double L0 = 2.0e-3, r = 0.9e-3, E = 30e9, G = E / 2.4, J = M_PI * std::pow(r, 4) / 2;
        ElementData a = element(1, {0, 0, 0}, 1e-3), b = element(2, vscale(dir, L0), 0.9e-3);
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        // when b spins about the axis by dtheta in one step,
        const double dt = 1e-6, dth = 1e-4;
        b.angular_velocity = vscale(dir, dth / dt);
        const ContactResult res = m.calculateForce(a, b, dt, pr.data());
        // then M_bx = G J / L0 dtheta (eqs 3-10) and the torques on the particles are opposite along the axis.
        const double Mx = G * J / L0 * dth;
        CHECK_CLOSE(pr[kF + 9], Mx, 1e-12, 0);
        CHECK_CLOSE(pr[kF + 3], -Mx, 1e-12, 0);
        for (int i : {0, 1, 2, 4, 5, 6, 7, 8, 10, 11}) CHECK_CLOSE(pr[kF + i], 0.0, 0, 1e-12 * Mx / L0);
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(res.element2.torque[c], -Mx * dir[c], 1e-12, 1e-12 * Mx);
            CHECK_CLOSE(res.element1.torque[c], Mx * dir[c], 1e-12, 1e-12 * Mx);
        }
        CHECK_CLOSE(bondStresses(pr.data()).shear, Mx * r / J, 1e-12, 0);  // eqs 26-30
        CHECK_CLOSE(res.energy.twist, 0.5 * G * J / L0 * dth * dth, 1e-12, 0);
        // and the carried frame turned about the axis by the mean spin dtheta/2.
        if (rule == FrameRule::Carried) {
            Props p0(TimoshenkoBeamBond::propertySize());
            m.initialiseBond(a, b, p0.data());
            CHECK_CLOSE(vdot(frameRow(pr, 1), frameRow(p0, 1)), std::cos(dth / 2), 1e-12, 0);
            CHECK_CLOSE(vdot(frameRow(pr, 1), frameRow(p0, 2)), std::sin(dth / 2), 1e-9, 0);  // e2'' = cos e2 + sin e3
        }
    }
}

static void testBeamClosedForms() {
    // The paper's beam: E = 200 GPa, nu = 0.3, r_b = 0.1 m (absolute), f_s = 10/9.
    BondParameters p{200e9, 0.3};
    p.radius = 0.1;
    const TimoshenkoBeamBond m = model(p);
    const double E = 200e9, G = E / 2.6, r = 0.1, A = M_PI * r * r, I = M_PI * std::pow(r, 4) / 4, fs = 10.0 / 9.0;

    // Cantilever of one bond (L = 3 m): end a clamped, load P at end b, in both bending planes.
    // Timoshenko's closed form is exact for the element, so 1e-12 (the 2x2 solve loses ~2 digits
    // to K2 K5 - K3^2 cancellation at most: Phi ~ 0.0096 here).
    {
        const double L = 3.0, P = 1e5;
        const ElementData a = element(1, {0, 0, 0}, 0.5), b = element(2, {L, 0, 0}, 0.5);
        const Mat K = extractK(m, a, b);
        const double expected = P * L * L * L / (3 * E * I) + P * L * fs / (G * A);
        for (auto [d, th] : {std::pair<int, int>{7, 11}, {8, 10}}) {
            Mat Kr = {K[d * 12 + d], K[d * 12 + th], K[th * 12 + d], K[th * 12 + th]};
            const std::vector<double> x = solve(Kr, {P, 0.0}, 2);
            CHECK_CLOSE(x[0], expected, 1e-12, 0);
        }
        // The tip load also gives the cantilever's tip rotation P L^2 / (2 E I) (shear adds none).
        Mat Kr = {K[7 * 12 + 7], K[7 * 12 + 11], K[11 * 12 + 7], K[11 * 12 + 11]};
        CHECK_CLOSE(solve(Kr, {P, 0.0}, 2)[1], P * L * L / (2 * E * I), 1e-12, 0);
    }

    // Simply supported beam, L = 6 m, W = 100 kN at mid-span, 3 nodes / 2 bonds assembled from the
    // core's K (read through calculateForce), linear solve: W L^3/(48 E I) + W L f_s/(4 G A).
    {
        const double L = 6.0, W = 1e5;
        std::vector<ElementData> nodes = {element(0, {0, 0, 0}, 1.5), element(1, {3, 0, 0}, 1.5), element(2, {6, 0, 0}, 1.5)};
        const int n = 18;
        Mat Kg(n * n, 0.0);
        for (int e = 0; e < 2; ++e) {
            Props pr(TimoshenkoBeamBond::propertySize());
            m.initialiseBond(nodes[e], nodes[e + 1], pr.data());
            const Mat Kl = extractK(m, nodes[e], nodes[e + 1]);
            // global = T^T Kl T with T = diag(Q, Q, Q, Q)
            double Q[9];
            std::memcpy(Q, pr.data() + TimoshenkoBeamBond::kFrame, sizeof Q);
            Mat T(144, 0.0);
            for (int blk = 0; blk < 4; ++blk)
                for (int i = 0; i < 3; ++i)
                    for (int j = 0; j < 3; ++j) T[(3 * blk + i) * 12 + 3 * blk + j] = Q[3 * i + j];
            for (int i = 0; i < 12; ++i)
                for (int j = 0; j < 12; ++j) {
                    double s = 0;
                    for (int k = 0; k < 12; ++k)
                        for (int l = 0; l < 12; ++l) s += T[k * 12 + i] * Kl[k * 12 + l] * T[l * 12 + j];
                    Kg[(6 * e + i) * n + 6 * e + j] += s;
                }
        }
        // Supports: node 0 pinned (translations) with twist held; node 2 roller (y, z held).
        const std::vector<int> fixed = {0, 1, 2, 3, 13, 14};
        std::vector<int> freeDof;
        for (int i = 0; i < n; ++i)
            if (std::find(fixed.begin(), fixed.end(), i) == fixed.end()) freeDof.push_back(i);
        const int nf = static_cast<int>(freeDof.size());
        Mat Kr(nf * nf);
        std::vector<double> rhs(nf, 0.0);
        for (int i = 0; i < nf; ++i) {
            for (int j = 0; j < nf; ++j) Kr[i * nf + j] = Kg[freeDof[i] * n + freeDof[j]];
            if (freeDof[i] == 7) rhs[i] = -W;  // node 1, y
        }
        const std::vector<double> x = solve(Kr, rhs, nf);
        const double defl = -x[std::find(freeDof.begin(), freeDof.end(), 7) - freeDof.begin()];
        const double theory = W * L * L * L / (48 * E * I) + W * L * fs / (4 * G * A);
        CHECK_CLOSE(defl, theory, 1e-10, 0);  // 11x11 solve, condition ~1e4: 1e-10 leaves margin
        CHECK(std::abs(defl * 1e3 - 28.7169) < 5e-5);  // the paper's theory value, 4 decimals
        std::printf("    simply supported beam, 3 nodes: %.6f mm (theory 28.7169)\n", defl * 1e3);
    }
}

// Bond directions: the 26 of {-1,0,1}^3 \ {0} (includes +-X, +-Y, +-Z) and 1e-9 rad off Z.
static std::vector<Vec3> testDirections() {
    std::vector<Vec3> dirs;
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = -1; k <= 1; ++k)
                if (i || j || k) dirs.push_back(vunit({double(i), double(j), double(k)}));
    dirs.push_back({std::sin(1e-9), 0.0, std::cos(1e-9)});
    dirs.push_back({0.0, -std::sin(1e-9), -std::cos(1e-9)});
    return dirs;
}

// Rigid rotation about the bond midpoint by omega for nsteps, leap-frog kinematics (positions
// exactly on the circle, velocities = chord / dt, spins = omega). Returns the final props.
static Props rigidRotation(const TimoshenkoBeamBond& m, const Vec3& dir, const Vec3& omega, int nsteps, double dt,
                           Props pr, ElementData a, ElementData b, std::vector<Vec3>* e2_history = nullptr) {
    const Vec3 c = vscale(vadd(a.position, b.position), 0.5);
    const Vec3 ra = vsub(a.position, c), rb = vsub(b.position, c);
    const Vec3 k = vunit(omega);
    const double w = vnorm(omega);
    (void)dir;
    for (int s = 1; s <= nsteps; ++s) {
        const Vec3 xa = vadd(c, rotate(ra, k, w * dt * s)), xb = vadd(c, rotate(rb, k, w * dt * s));
        a.velocity = vscale(vsub(xa, a.position), 1.0 / dt);
        b.velocity = vscale(vsub(xb, b.position), 1.0 / dt);
        a.position = xa;
        b.position = xb;
        a.angular_velocity = b.angular_velocity = omega;
        m.calculateForce(a, b, dt, pr.data());
        if (e2_history) e2_history->push_back(frameRow(pr, 1));
    }
    return pr;
}

static void testRigidRotation() {
    // Given a stress-free bond in each of the 28 directions, when it turns rigidly by Theta = 0.5 rad
    // in N = 5000 steps of phi = 1e-4 rad about an axis k with components across and along the bond,
    // then F stays near zero. Bound: step 3 reads the increments in the mean of the frames before
    // and after the step, whose rows are cos(phi/2) R^1/2 e_i + (1 - cos(phi/2)) (k . e_i) k for a
    // frame turned by R = rot(k, phi). The chord of the step, d_n - d_{n-1} = 2 sin(phi/2) k x R^1/2
    // d_{n-1}, is normal to k and to the mid-step axis: it reads as no axial increment at all, and as
    // a transverse one of sin(phi) against the spin increment phi (read exactly: (k . e_i) phi), a
    // mismatch phi - sin(phi) <= phi^3 / 6 per step. Summed over N steps with the couplings
    // 2 K3 / (K1 L0) = 3 r^2 / (L0^2 (1 + Phi)) < 1, every component is below N phi^3 / 6 =
    // Theta phi^2 / 6 = 8.3e-10 K1 L0 (moments: K1 L0^2); the axial one is the rounding of the
    // positions on the circle, whose length changes telescope (eps |x| / L0 ~ 2e-15; bound 1e-14
    // K1 L0); and the residue is second order in phi at fixed Theta (halving phi divides it by 4).
    // The old contract (increments read in the frame after the step) left a first-order stretch
    // L0 phi^2 / 2 per step here, 2.5e-5 K1 L0 in all.
    const TimoshenkoBeamBond m = model(concreteLike(FrameRule::Carried));
    const double L0 = 2e-3, dt = 1e-6, Theta = 0.5;
    auto residue = [&](const Vec3& dir, double phi, double* axial_out) {
        const int N = static_cast<int>(std::lround(Theta / phi));
        const ElementData a = element(10, {0.01, 0.02, -0.03}, 1e-3), b = element(11, vadd({0.01, 0.02, -0.03}, vscale(dir, L0)), 1e-3);
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        const Vec3 across = vunit(vcross(dir, {0.3, -0.5, 0.8}));
        const Vec3 omega = vscale(vunit(vadd(across, vscale(dir, 0.3))), phi / dt);
        pr = rigidRotation(m, dir, omega, N, dt, pr, a, b);
        const double K1 = pr[TimoshenkoBeamBond::kStiffness];
        double worst = 0;
        for (int i = 0; i < 12; ++i) worst = std::max(worst, std::abs(pr[kF + i]) / ((i / 3) % 2 ? K1 * L0 * L0 : K1 * L0));
        if (axial_out) *axial_out = pr[kF + 6] / (K1 * L0);
        // the frame followed the bond: e1 is the current axis.
        CHECK_CLOSE(vdot(frameRow(pr, 0), rotate(dir, vunit(omega), phi * N)), 1.0, 1e-12, 0);
        return worst;
    };
    const double phi = 1e-4, bound = (Theta / phi) * phi * phi * phi / 6;
    double worst = 0, worst_axial = 0;
    for (const Vec3& dir : testDirections()) {
        double axial = 0;
        const double w = residue(dir, phi, &axial);
        CHECK(w <= bound);
        CHECK(std::abs(axial) <= 1e-14);
        worst = std::max(worst, w);
        worst_axial = std::max(worst_axial, std::abs(axial));
    }
    const Vec3 offZ = testDirections()[26];
    const double ratio = residue(offZ, phi, nullptr) / residue(offZ, phi / 2, nullptr);
    CHECK(ratio > 3.9 && ratio < 4.1);
    std::printf("    rigid rotation: max |F|/(K1 L0) = %.3g (bound %.3g), axial %.3g; halving phi divides it by %.4f\n",
                worst, bound, worst_axial, ratio);
}

static void testFrameContinuity() {
    // Given a bond in the x-z plane at 0.3 rad from +Z, turning rigidly about y through +Z to -0.3 rad,
    const double L0 = 2e-3, phi = 1e-4, dt = 1e-6;
    const int N = 6000;
    const Vec3 dir = {std::sin(0.3), 0.0, std::cos(0.3)};
    const Vec3 omega = {0.0, -phi / dt, 0.0};
    double jump[2] = {0, 0};
    Vec3 fb_after[2], fb_expected[2];
    for (FrameRule rule : {FrameRule::Carried, FrameRule::Paper}) {
        const int ri = rule == FrameRule::Carried ? 0 : 1;
        const TimoshenkoBeamBond m = model(concreteLike(rule));
        ElementData a = element(1, {0, 0, 0}, 1e-3), b = element(2, vscale(dir, L0), 1e-3);
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        // preload: a transverse step of b along e3 (in the x-z plane) stores a shear force and bending
        // moments; the axis stays in the x-z plane and crosses +Z between two steps,
        const double d = 1e-6;
        b.velocity = vscale(frameRow(pr, 2), d / dt);
        b.position = vadd(b.position, vscale(frameRow(pr, 2), d));
        const ContactResult r0 = m.calculateForce(a, b, dt, pr.data());
        std::vector<Vec3> e2s{frameRow(pr, 1)};
        pr = rigidRotation(m, dir, omega, N, dt, pr, a, b, &e2s);
        for (std::size_t s = 1; s < e2s.size(); ++s) jump[ri] = std::max(jump[ri], vnorm(vsub(e2s[s], e2s[s - 1])));
        // the reaction on b should turn with the bond: compare with the rotated preload, the whole
        // force (a rigid rotation adds no axial increment, see testRigidRotation).
        const Vec3 Fb{pr[kF + 6], pr[kF + 7], pr[kF + 8]};
        fb_after[ri] = vscale(toGlobal(pr, Fb), -1.0);
        fb_expected[ri] = rotate(r0.element2.force, vunit(omega), phi * N);
    }
    // then the carried frame moves by at most ~phi per step (it turns with the bond, 1% margin),
    CHECK(jump[0] <= 1.01 * phi);
    CHECK(vnorm(fb_expected[0]) > 0);
    // the paper's frame flips e2 from +y to -y as the axis crosses Z (|jump| = 2),
    CHECK(jump[1] > 1.9);
    // so the carried rule keeps the stored shear force attached to the bond, the paper rule reverses it.
    const double f0 = vnorm(fb_expected[0]);
    CHECK(vnorm(vsub(fb_after[0], fb_expected[0])) <= 1e-3 * f0);
    CHECK(vnorm(vsub(fb_after[1], fb_expected[1])) >= 1.9 * f0);
    std::printf("    through +Z: max frame jump carried %.3g, paper %.3g; force on b off by %.3g, %.3g (relative)\n",
                jump[0], jump[1], vnorm(vsub(fb_after[0], fb_expected[0])) / f0, vnorm(vsub(fb_after[1], fb_expected[1])) / f0);
}

static void testFailure() {
    BondParameters p = concreteLike();
    p.tensile_strength = 1e6;
    p.compressive_strength = 5e6;
    p.shear_strength = 1e6;
    const TimoshenkoBeamBond m = model(p);
    const double L0 = 2e-3, rad = 1e-3, E = 30e9, A = M_PI * rad * rad, dt = 1e-6;
    const Vec3 dir = vunit({1, 1, 0});
    auto fresh = [&](Props& pr, ElementData& a, ElementData& b) {
        a = element(1, {0, 0, 0}, 1e-3);
        b = element(2, vscale(dir, L0), 1e-3);
        pr.assign(TimoshenkoBeamBond::propertySize(), 0.0);
        m.initialiseBond(a, b, pr.data());
    };
    auto axialStep = [&](Props& pr, ElementData& a, ElementData& b, double dL) {
        b.velocity = vscale(dir, dL / dt);
        b.position = vadd(b.position, vscale(dir, dL));
        return m.calculateForce(a, b, dt, pr.data());
    };
    Props pr;
    ElementData a, b;
    // Tension below then above S_T: survives, then breaks in tension with no force, for good.
    fresh(pr, a, b);
    const double dL90 = 0.9 * 1e6 * L0 / E;
    ContactResult r = axialStep(pr, a, b, dL90);
    CHECK(r.intact && r.failure == NotFailed);
    CHECK_CLOSE(r.sigma_tensile, 0.9e6, 1e-9, 0);
    r = axialStep(pr, a, b, 0.2 * 1e6 * L0 / E);
    CHECK(r.failed_now && r.failure == TensileFailure && !r.intact);
    CHECK_CLOSE(r.sigma_tensile, 1.1e6, 1e-9, 0);  // the stress that broke it is reported
    CHECK(pr[TimoshenkoBeamBond::kFailure] == TensileFailure);
    for (int c = 0; c < 3; ++c) CHECK(r.element1.force[c] == 0 && r.element2.force[c] == 0 && r.element2.torque[c] == 0);
    CHECK(r.energy.total == 0);
    const Props frozen = pr;
    r = axialStep(pr, a, b, 1e-7);
    CHECK(!r.failed_now && r.failure == TensileFailure && !r.intact && r.element2.force[0] == 0);
    CHECK(pr == frozen);  // a broken bond is never updated again
    // Compression: breaks at S_C = 5 S_T in compression (sigma_C = -F/A).
    fresh(pr, a, b);
    r = axialStep(pr, a, b, -4.9e6 * L0 / E);
    CHECK(r.intact);
    r = axialStep(pr, a, b, -0.2e6 * L0 / E);
    CHECK(r.failed_now && r.failure == CompressiveFailure);
    CHECK_CLOSE(r.sigma_compressive, 5.1e6, 1e-9, 0);
    // Twist: shear failure, tau = |M_x| r / J.
    fresh(pr, a, b);
    const double J = M_PI * std::pow(rad, 4) / 2, G = E / 2.4;
    const double dth = 1.05e6 * J / rad / (G * J / L0);
    b.angular_velocity = vscale(dir, dth / dt);
    r = m.calculateForce(a, b, dt, pr.data());
    CHECK(r.failed_now && r.failure == ShearFailure);
    CHECK_CLOSE(r.tau_shear, 1.05e6, 1e-9, 0);
    // Transverse shear: tau = (4/3) |F_t| / A (eq 29) at K2 d; bending also loads the ends by
    // r M/I with M = K3 d at both ends (sigma_T = sigma_C when F_n = 0).
    {
        BondParameters q = concreteLike();
        q.shear_strength = 1e9;
        const TimoshenkoBeamBond ms = model(q);
        fresh(pr, a, b);
        ms.initialiseBond(a, b, pr.data());
        const double d = 1e-9, K2 = pr[TimoshenkoBeamBond::kStiffness + 1], K3 = pr[TimoshenkoBeamBond::kStiffness + 2];
        const double I = M_PI * std::pow(rad, 4) / 4;
        b.angular_velocity = {0, 0, 0};
        b.velocity = vscale(frameRow(pr, 2), d / dt);
        r = ms.calculateForce(a, b, dt, pr.data());
        CHECK(r.intact);
        CHECK_CLOSE(r.tau_shear, (4.0 / 3.0) * K2 * d / A, 1e-9, 0);
        CHECK_CLOSE(r.sigma_tensile, rad * K3 * d / I, 1e-9, 0);
        CHECK_CLOSE(r.sigma_compressive, r.sigma_tensile, 1e-12, 0);
    }
    // Mode selection: the largest stress/strength ratio wins (twist ratio 2 over tension ratio 1.5),
    fresh(pr, a, b);
    b.velocity = vscale(dir, 1.5e6 * L0 / E / dt);
    b.angular_velocity = vscale(dir, 2.0e6 * J / rad / (G * J / L0) / dt);
    r = m.calculateForce(a, b, dt, pr.data());
    CHECK(r.failure == ShearFailure);
    // and exact ties go tensile, then compressive, then shear. Stresses are read with infinite
    // strengths, then the strengths are set to exactly those stresses and a zero step re-evaluates.
    {
        BondParameters q = concreteLike();
        q.tensile_strength = 1e300;  // finite: the model checks breakage; the strengths are set per bond below
        const TimoshenkoBeamBond mi = model(q);
        auto tie = [&](const Vec3& vb, const Vec3& wb, bool t, bool c, bool s) {
            ElementData a2 = element(1, {0, 0, 0}, 1e-3), b2 = element(2, vscale(dir, L0), 1e-3);
            Props p2(TimoshenkoBeamBond::propertySize());
            mi.initialiseBond(a2, b2, p2.data());
            b2.velocity = vb;
            b2.angular_velocity = wb;
            mi.calculateForce(a2, b2, dt, p2.data());
            const BondStresses r1 = bondStresses(p2.data());
            p2[TimoshenkoBeamBond::kStrength + 0] = t ? r1.tensile : INFINITY;
            p2[TimoshenkoBeamBond::kStrength + 1] = c ? r1.compressive : INFINITY;
            p2[TimoshenkoBeamBond::kStrength + 2] = s ? r1.shear : INFINITY;
            b2.velocity = b2.angular_velocity = {0, 0, 0};
            return mi.calculateForce(a2, b2, dt, p2.data()).failure;
        };
        const Vec3 bend = vscale(frameRow(pr, 2), 1e-3);  // transverse: sigma_T = sigma_C, tau > 0
        CHECK(tie(bend, {0, 0, 0}, true, true, true) == TensileFailure);
        CHECK(tie(bend, {0, 0, 0}, false, true, true) == CompressiveFailure);
        CHECK(tie(bend, {0, 0, 0}, false, false, true) == ShearFailure);
        CHECK(tie(bend, {0, 0, 0}, false, false, false) == NotFailed);
    }
    // A strength clipped to zero fails at the first step, even at zero stress (sigma >= S).
    fresh(pr, a, b);
    pr[TimoshenkoBeamBond::kStrength + 2] = 0.0;
    b.velocity = b.angular_velocity = {0, 0, 0};
    r = m.calculateForce(a, b, dt, pr.data());
    CHECK(r.failed_now && r.failure == ShearFailure);
    // A never-initialised property block (length0 = 0) applies nothing.
    Props blank(TimoshenkoBeamBond::propertySize(), 0.0);
    r = m.calculateForce(a, b, dt, blank.data());
    CHECK(!r.intact && r.failure == NotFailed && r.element1.force[0] == 0);
}

static void testStrengths() {
    // The generator's published first output,
    CHECK(splitmix64(0) == 0xE220A8397B1DCDAFULL);
    // values from an independent Python transcription of section 5 (exact to 1e-15: same libm ops),
    CHECK_CLOSE(bondStandardNormal(1, 1, 2), 1.415994245126673, 1e-14, 0);
    CHECK_CLOSE(bondStandardNormal(7, 1, 2), -0.3679211255511935, 1e-14, 0);
    CHECK_CLOSE(bondStandardNormal(12345, 17, 4242), 0.07825908331261044, 1e-14, 0);
    // independent of the order of the ids,
    CHECK(bondStandardNormal(12345, 4242, 17) == bondStandardNormal(12345, 17, 4242));
    // standard normal over many bonds (n = 2e5: standard errors 0.0022 and 0.0032),
    double s1 = 0, s2 = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const double x = bondStandardNormal(3, i, i + 1 + (i % 7));
        s1 += x;
        s2 += x * x;
    }
    const double mean = s1 / n, var = s2 / n - mean * mean;
    CHECK(std::abs(mean) < 0.012);
    CHECK(std::abs(var - 1) < 0.02);
    // clipped to [0, 2 S] (cov 3 makes both clips frequent),
    int low = 0, high = 0;
    for (int i = 0; i < 2000; ++i) {
        const BondStrengths S = drawBondStrengths(9, i, 5000 + i, 1e6, 5e6, 1e6, 3.0, 3.0, 0.5, StrengthLimit::Clip);
        CHECK(S.tensile >= 0 && S.tensile <= 2e6 && S.compressive >= 0 && S.compressive <= 1e7);
        CHECK(S.shear >= 0.5e6 * 0 && S.shear <= 2e6);
        low += S.tensile == 0;
        high += S.tensile == 2e6;
        const double N = bondStandardNormal(9, i, 5000 + i);
        CHECK(S.tensile == std::clamp(1e6 * (1 + 3.0 * N), 0.0, 2e6));
    }
    CHECK(low > 100 && high > 100);
    CHECK(drawStrength(INFINITY, 3.0, -5.0) == INFINITY);
    CHECK(drawStrength(2.5e6, 0.0, 1.7) == 2.5e6);
    // and in a model: the same bond gets the same strengths whatever the pair order or instance.
    BondParameters p = concreteLike();
    p.tensile_strength = 2e6;
    p.compressive_strength = 1e7;
    p.shear_strength = 3e6;
    p.cov_tensile = 0.8;
    p.cov_shear = 0.8;
    p.seed = 42;
    const TimoshenkoBeamBond m1 = model(p), m2 = model(p);
    const ElementData a = element(77, {0, 0, 0}, 1e-3), b = element(13, {2e-3, 0, 0}, 1e-3);
    Props p1(TimoshenkoBeamBond::propertySize()), p2(TimoshenkoBeamBond::propertySize());
    m1.initialiseBond(a, b, p1.data());
    m2.initialiseBond(b, a, p2.data());
    CHECK(p1 == p2);
    const double N = bondStandardNormal(42, 13, 77);
    CHECK(p1[TimoshenkoBeamBond::kStrength] == drawStrength(2e6, 0.8, N));
    CHECK(p1[TimoshenkoBeamBond::kStrength + 1] == 1e7);  // cov_C = 0
    CHECK(p1[TimoshenkoBeamBond::kStrength + 2] == drawStrength(3e6, 0.8, N));
    p.seed = 43;
    const TimoshenkoBeamBond m3 = model(p);
    Props p3(TimoshenkoBeamBond::propertySize());
    m3.initialiseBond(a, b, p3.data());
    CHECK(p3[TimoshenkoBeamBond::kStrength] != p1[TimoshenkoBeamBond::kStrength]);
}

static void testTruncatedStrengths() {
    // Given cov 0.8 (the paper's), the truncated reading of eq 34 over 2e5 bonds,
    const int n = 200000;
    const double bound = 1.0 / 0.8;
    double s1 = 0, s2 = 0;
    int redrawn = 0;
    for (int i = 0; i < n; ++i) {
        const double first = bondStandardNormal(3, i, i + 1 + (i % 7));
        const double x = bondStandardNormal(3, i, i + 1 + (i % 7), StrengthLimit::Truncate, bound);
        // keeps every in-range first draw (so the two readings differ only on the clipped bonds),
        if (std::abs(first) <= bound) CHECK(x == first);
        redrawn += std::abs(first) > bound;
        CHECK(std::abs(x) <= bound);
        s1 += x;
        s2 += x * x;
    }
    // redraws the 21.1 % outside +-1.25 (2 (1 - Phi(1.25)); standard error 0.09 % at n = 2e5),
    CHECK(std::abs(redrawn / double(n) - 0.2113) < 0.005);
    // and has the truncated normal's moments: mean 0, variance 1 - 2 c phi(c) / (2 Phi(c) - 1) = 0.4210
    // for c = 1.25 (standard errors 0.0015 and 0.0010: tolerances are 5 of them).
    const double mean = s1 / n, var = s2 / n - mean * mean;
    CHECK(std::abs(mean) < 0.0075);
    CHECK(std::abs(var - 0.4210) < 0.005);
    // The chain is section 5's: the second draw uses h1 = splitmix64(splitmix64(h0)).
    for (long i = 0;; ++i) {
        if (std::abs(bondStandardNormal(11, i, i + 1)) <= bound) continue;
        const std::uint64_t h0 = splitmix64(splitmix64(splitmix64(11) ^ std::uint64_t(i)) ^ std::uint64_t(i + 1));
        const std::uint64_t h1 = splitmix64(splitmix64(h0)), g1 = splitmix64(h1);
        const double u1 = (double(h1 >> 11) + 0.5) / 9007199254740992.0, u2 = double(g1 >> 11) / 9007199254740992.0;
        const double n1 = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
        if (std::abs(n1) <= bound) {
            CHECK(bondStandardNormal(11, i, i + 1, StrengthLimit::Truncate, bound) == n1);
            break;
        }
    }
    // Strengths then never clip: no zero and no 2 S_mean, all three from the same N, order-free.
    for (int i = 0; i < 5000; ++i) {
        const BondStrengths S = drawBondStrengths(9, 5000 + i, i, 105e6, 525e6, 105e6, 0.8, 0.0, 0.8, StrengthLimit::Truncate);
        const BondStrengths T = drawBondStrengths(9, i, 5000 + i, 105e6, 525e6, 105e6, 0.8, 0.0, 0.8, StrengthLimit::Truncate);
        CHECK(S.tensile > 0 && S.tensile < 2 * 105e6 && S.tensile == S.shear && S.compressive == 525e6);
        CHECK(S.tensile == T.tensile);
    }
    // A bad limit is refused, naming the key.
    BondParameters q{30e9, 0.2};
    q.strength_limit = static_cast<StrengthLimit>(7);
    TimoshenkoBeamBond m;
    bool named = false;
    try {
        m.setup(q);
    } catch (const ParameterError& e) {
        named = std::string(e.what()).find("bond.strength_limit") != std::string::npos;
    }
    CHECK(named);
}

static void testUnbreakableSkipsStresses() {
    // Given the same loaded bond in a model with infinite strengths and in one with a finite one,
    const Vec3 dir = vunit({0.3, 0.4, -0.8});
    const double L0 = 2.0e-3, dt = 1e-6;
    BondParameters finite = concreteLike();
    finite.tensile_strength = 1e12;
    const TimoshenkoBeamBond unbreakable = model(concreteLike()), breakable = model(finite);
    CHECK(!unbreakable.checksBreakage() && breakable.checksBreakage());
    ElementData a = element(1, {0, 0, 0}, 1e-3), b = element(2, vscale(dir, L0), 0.9e-3);
    b.velocity = {2e-3, -1e-3, 3e-3};
    b.angular_velocity = {0.5, 0.2, -0.4};
    Props pu(TimoshenkoBeamBond::propertySize()), pb(TimoshenkoBeamBond::propertySize());
    unbreakable.initialiseBond(a, b, pu.data());
    breakable.initialiseBond(a, b, pb.data());
    const ContactResult ru = unbreakable.calculateForce(a, b, dt, pu.data());
    const ContactResult rb = breakable.calculateForce(a, b, dt, pb.data());
    // then both apply the same forces (bit for bit: the stresses do not feed back),
    for (int i = 0; i < 12; ++i) CHECK(pu[kF + i] == pb[kF + i]);
    for (int c = 0; c < 3; ++c) CHECK(ru.element2.force[c] == rb.element2.force[c] && ru.element1.torque[c] == rb.element1.torque[c]);
    // the unbreakable step evaluates no stress (NaN in the result, the state slots untouched),
    CHECK(std::isnan(ru.sigma_tensile) && std::isnan(ru.sigma_compressive) && std::isnan(ru.tau_shear));
    for (int c = 0; c < 3; ++c) CHECK(pu[TimoshenkoBeamBond::kStress + c] == 0.0);
    // and bondStresses gives on demand what the breakable step evaluated.
    const BondStresses su = bondStresses(pu.data());
    CHECK(su.tensile == rb.sigma_tensile && su.compressive == rb.sigma_compressive && su.shear == rb.tau_shear);
    // The stress slots hold only the stresses that broke a bond: an intact breakable bond leaves them 0.
    CHECK(pb[TimoshenkoBeamBond::kStress] == 0.0 && rb.sigma_tensile > 0);
}

static void testFailureScreenMissesNoFailure() {
    // Given bonds whose end forces are set directly (a step with zero velocities leaves them as they
    // are) across the failure surface, scaled so that about half sit within 1e-6 of it,
    BondParameters p = concreteLike();
    p.tensile_strength = 3e6;
    p.compressive_strength = 20e6;
    p.shear_strength = 4e6;
    const TimoshenkoBeamBond m = model(p);
    const ElementData a = element(1, {0, 0, 0}, 1e-3), b = element(2, {1.3e-3, 0.9e-3, -0.8e-3}, 0.8e-3);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    int failed = 0, checked = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        const double A = pr[TimoshenkoBeamBond::kSection + 1];
        double F[12];
        for (double& f : F) f = u(rng);
        for (int c = 0; c < 3; ++c) F[6 + c] = -F[c];  // equal and opposite end forces
        F[9] = -F[3];
        for (int i = 0; i < 12; ++i) pr[kF + i] = F[i];
        // scale the forces so that the worst stress ratio is 1 +- a random amount down to 1e-9
        const BondStresses st0 = bondStresses(pr.data());
        const double ratio = std::max({st0.tensile / p.tensile_strength, st0.compressive / p.compressive_strength,
                                       st0.shear / p.shear_strength});
        const double target = 1.0 + (trial % 2 ? 1.0 : -1.0) * std::pow(10.0, -9.0 + 8.0 * (u(rng) + 1.0) / 2.0);
        for (int i = 0; i < 12; ++i) pr[kF + i] *= target / ratio;
        (void)A;
        const BondStresses st = bondStresses(pr.data());
        const double* S = pr.data() + TimoshenkoBeamBond::kStrength;
        const bool exact = st.tensile >= S[0] || st.compressive >= S[1] || st.shear >= S[2];
        const ContactResult r = m.calculateForce(a, b, 1e-7, pr.data());
        // then the kernel (with its square-root-free screen) fails exactly the bonds the criterion fails
        CHECK(r.failed_now == exact);
        failed += exact ? 1 : 0;
        ++checked;
    }
    CHECK(failed > checked / 3 && failed < 2 * checked / 3);
    std::printf("    %d of %d bonds within 1e-9..0.1 of the failure surface failed, screen and criterion agree\n", failed, checked);
}

static void testTimeSteps() {
    // Rayleigh by hand: r = 1 mm, rho = 2500, E = 1 GPa, nu = 0.25 -> 8.561364364599519e-6 s.
    CHECK_CLOSE(rayleighTimeStep(1e-3, 2500, 1e9, 0.25), 8.561364364599519e-06, 1e-14, 0);
    // Two particles (m 1, 4; I 0.1, 0.4), K = (100, 10, 5, 2, 3, -1): by hand
    //   dt_b = min(2 sqrt(1/100), 2 sqrt(0.1/3)) = 0.2,
    //   row_t(0) = 100 + 50 + 5/sqrt(0.1) + 5/sqrt(0.4) = 173.71708245126283 -> dt_G = 0.15174302316782678.
    std::vector<BondStiffness> one = {{0, 1, 100, 10, 5, 2, 3, -1}};
    BondedTimeStep t = bondedTimeStep(one, {1, 4}, {0.1, 0.4});
    CHECK_CLOSE(t.dt_bond, 0.2, 1e-14, 0);
    CHECK_CLOSE(t.dt_network, 0.15174302316782678, 1e-14, 0);
    // with particle 0's translations blocked the largest row is row_t(1) = 86.85854122563141.
    t = bondedTimeStep(one, {1, 4}, {0.1, 0.4}, {1, 0}, {});
    CHECK_CLOSE(t.dt_network, 0.21459704135943544, 1e-14, 0);
    CHECK_CLOSE(t.dt_bond, 0.2, 1e-14, 0);  // the paper's estimate ignores blocking
    // Chain of three equal particles (m 1, I 0.1), two bonds K = (100, 10, 5, 2, 3, 1): the middle
    // particle's row is twice an end's: 2 (200 + 10/sqrt(0.1)) = 463.2455532033676.
    std::vector<BondStiffness> chain = {{0, 1, 100, 10, 5, 2, 3, 1}, {1, 2, 100, 10, 5, 2, 3, 1}};
    t = bondedTimeStep(chain, {1, 1, 1}, {0.1, 0.1, 0.1});
    CHECK_CLOSE(t.dt_network, 0.09292324469712547, 1e-14, 0);
    CHECK_CLOSE(t.dt_bond, 0.2, 1e-14, 0);
    CHECK(bondedTimeStep(std::vector<BondStiffness>{}, {1.0}, {1.0}).dt_network == INFINITY);
    CHECK(bondedTimeStep(chain, {1, 1, 1}, {0.1, 0.1, 0.1}, {1, 1, 1}, {1, 1, 1}).dt_network == INFINITY);
    CHECK(criticalTimeStep({0.2, 0.1}, 0.05, true, 0.0) == 0.05);
    CHECK(criticalTimeStep({0.2, 0.1}, 0.05, false, 0.0) == 0.1);
    // Cundall damping alpha = 0.5 divides by sqrt(1.5) (tests/test_time_step_damping.py measures the limit)
    CHECK_CLOSE(criticalTimeStep({0.2, 0.1}, 0.05, true, 0.5), 0.05 / std::sqrt(1.5), 1e-15, 0);
    CHECK_CLOSE(dampingTimeStepFactor(0.0), 1.0, 0, 0);
    CHECK_THROWS(ParameterError, dampingTimeStepFactor(1.0));
    CHECK_THROWS(ParameterError, criticalTimeStep({0.2, 0.1}, 0.05, true, -0.1));
    CHECK_THROWS(std::invalid_argument, bondedTimeStep(std::vector<BondStiffness>{{0, 5, 1, 1, 1, 1, 1, 1}}, {1.0, 1.0}, {1.0, 1.0}));
    // The bound holds for a real bond: omega_max^2 of M^-1/2 K M^-1/2 (Jacobi) <= the largest row.
    const TimoshenkoBeamBond m = model(concreteLike());
    const Vec3 dir = vunit({0.2, -0.7, 0.4});
    const ElementData a = element(1, {0, 0, 0}, 1e-3), b = element(2, vscale(dir, 2.1e-3), 1.4e-3);
    Props pr(TimoshenkoBeamBond::propertySize());
    m.initialiseBond(a, b, pr.data());
    const Mat K = extractK(m, a, b);  // local frame: eigenvalues are frame independent
    const double rho = 2600;
    const double ma = rho * 4 / 3 * M_PI * std::pow(1e-3, 3), mb = rho * 4 / 3 * M_PI * std::pow(1.4e-3, 3);
    const double Ia = 0.4 * ma * 1e-6, Ib = 0.4 * mb * 1.96e-6;
    const double w[12] = {ma, ma, ma, Ia, Ia, Ia, mb, mb, mb, Ib, Ib, Ib};
    Mat Kn(144);
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) Kn[i * 12 + j] = K[i * 12 + j] / std::sqrt(w[i] * w[j]);
    const double w2 = eigenvaluesSymmetric(Kn, 12).back();
    const double* k = pr.data() + TimoshenkoBeamBond::kStiffness;
    t = bondedTimeStep({{0, 1, k[0], k[1], k[2], k[3], k[4], k[5]}}, {ma, mb}, {Ia, Ib});
    CHECK(t.dt_network <= 2 / std::sqrt(w2) * (1 + 1e-12));
    std::printf("    2-particle bond: dt_G = %.4g s, exact 2/omega_max = %.4g s, dt_b = %.4g s\n", t.dt_network,
                2 / std::sqrt(w2), t.dt_bond);
}

static void testParameterErrors() {
    auto expectError = [&](const std::function<void()>& f, const std::string& key, const std::string& prefix) {
        try {
            f();
            ++g_fail;
            std::printf("    FAIL: no ParameterError for %s\n", key.c_str());
        } catch (const ParameterError& e) {
            const std::string what = e.what();
            if (e.key() != key || what.rfind(prefix, 0) != 0 || what.find("must") == std::string::npos) {
                ++g_fail;
                std::printf("    FAIL: key '%s' message '%s' (expected key %s, prefix '%s')\n", e.key().c_str(),
                            what.c_str(), key.c_str(), prefix.c_str());
            }
        }
    };
    auto bad = [&](const std::function<void(BondParameters&)>& edit, const std::string& key, const std::string& prefix) {
        BondParameters p = concreteLike();
        edit(p);
        TimoshenkoBeamBond m;
        expectError([&] { m.setup(p); }, key, prefix);
        CHECK(!m.isSetUp());
    };
    bad([](BondParameters& p) { p.young = -1; }, "bond.young", "bond.young = -1: must be > 0");
    bad([](BondParameters& p) { p.young = INFINITY; }, "bond.young", "bond.young = inf: must");
    bad([](BondParameters& p) { p.poisson = 0.5; }, "bond.poisson", "bond.poisson = 0.5: must be in [0, 0.5)");
    bad([](BondParameters& p) { p.poisson = NAN; }, "bond.poisson", "bond.poisson = nan: ");
    bad([](BondParameters& p) { p.shear_form_factor = 0; }, "bond.shear_form_factor", "bond.shear_form_factor = 0: ");
    bad([](BondParameters& p) { p.radius = -0.1; }, "bond.radius", "bond.radius = -0.1: must be >= 0");
    bad([](BondParameters& p) { p.radius_multiplier = 0; }, "bond.radius_multiplier", "bond.radius_multiplier = 0: ");
    bad([](BondParameters& p) { p.contact_radius_multiplier = -1; }, "bond.contact_radius_multiplier",
        "bond.contact_radius_multiplier = -1: ");
    bad([](BondParameters& p) { p.tensile_strength = 0; }, "bond.tensile_strength", "bond.tensile_strength = 0: ");
    bad([](BondParameters& p) { p.compressive_strength = NAN; }, "bond.compressive_strength", "bond.compressive_strength = nan: ");
    bad([](BondParameters& p) { p.shear_strength = -5; }, "bond.shear_strength", "bond.shear_strength = -5: ");
    bad([](BondParameters& p) { p.cov_compressive = -0.1; }, "bond.cov_compressive", "bond.cov_compressive = -0.1: ");
    bad([](BondParameters& p) { p.cov_tensile = INFINITY; }, "bond.cov_tensile", "bond.cov_tensile = inf: ");
    bad([](BondParameters& p) { p.cov_shear = NAN; }, "bond.cov_shear", "bond.cov_shear = nan: ");
    bad([](BondParameters& p) { p.frame_rule = static_cast<FrameRule>(7); }, "bond.frame_rule", "bond.frame_rule = 7: must be carried or paper");
    // Infinite strengths are allowed; eta below 1 is allowed (bonds only between overlapping particles).
    {
        BondParameters p = concreteLike();
        p.contact_radius_multiplier = 0.9;
        TimoshenkoBeamBond m;
        m.setup(p);
        CHECK(m.isSetUp());
    }
    // The contact model names its keys the same way.
    auto badContact = [&](const std::function<void(ContactMaterial&)>& edit, const std::string& key, const std::string& prefix) {
        ContactMaterial c{2600, 30e9, 0.2, 0.5, 0.05, 0.5};
        edit(c);
        HertzMindlinContact h;
        expectError([&] { h.setup(c); }, key, prefix);
    };
    badContact([](ContactMaterial& c) { c.density = 0; }, "contact.density", "contact.density = 0: ");
    badContact([](ContactMaterial& c) { c.young = -2e9; }, "contact.young", "contact.young = -2e+09: ");
    badContact([](ContactMaterial& c) { c.poisson = 0.7; }, "contact.poisson", "contact.poisson = 0.7: ");
    badContact([](ContactMaterial& c) { c.friction = -1; }, "contact.friction", "contact.friction = -1: ");
    badContact([](ContactMaterial& c) { c.rolling_friction = NAN; }, "contact.rolling_friction", "contact.rolling_friction = nan: ");
    badContact([](ContactMaterial& c) { c.restitution = 0; }, "contact.restitution", "contact.restitution = 0: ");
    // Per-bond inputs: same id, coincident centres, bad radius.
    const TimoshenkoBeamBond m = model(concreteLike());
    Props pr(TimoshenkoBeamBond::propertySize());
    CHECK_THROWS(std::invalid_argument, m.initialiseBond(element(4, {0, 0, 0}, 1e-3), element(4, {1e-3, 0, 0}, 1e-3), pr.data()));
    CHECK_THROWS(std::invalid_argument, m.initialiseBond(element(4, {1, 1, 1}, 1e-3), element(5, {1, 1, 1}, 1e-3), pr.data()));
    CHECK_THROWS(std::invalid_argument, m.initialiseBond(element(4, {0, 0, 0}, 0.0), element(5, {1e-3, 0, 0}, 1e-3), pr.data()));
    CHECK_THROWS(std::invalid_argument, m.initialiseBond(element(4, {0, 0, 0}, 1e-3), element(5, {1e-3, 0, 0}, NAN), pr.data()));
    CHECK_THROWS(ParameterError, rayleighTimeStep(1e-3, 2500, 1e9, 0.6));
}

static void testEnergy() {
    // Given random single increments from zero, then U(F) = 1/2 du^T K du with du the local
    // increments in the mean of the frames before and after the step (step 3) and K the printed
    // matrix (exact for the linear element).
    const TimoshenkoBeamBond m = model(concreteLike());
    Rng rng;
    for (int trial = 0; trial < 20; ++trial) {
        const Vec3 dir = vunit(rng.vec());
        ElementData a = element(1, rng.vec(), 1e-3), b = element(2, {0, 0, 0}, 1.3e-3);
        b.position = vadd(a.position, vscale(dir, 2.2e-3));
        Props pr(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, pr.data());
        const double dt = 1e-7;
        a.velocity = vscale(rng.vec(), 1e-2);
        b.velocity = vscale(rng.vec(), 1e-2);
        a.angular_velocity = vscale(rng.vec(), 10.0);
        b.angular_velocity = vscale(rng.vec(), 10.0);
        const Props before = pr;
        const ContactResult res = m.calculateForce(a, b, dt, pr.data());
        auto meanRow = [&](int i) { return vscale(vadd(frameRow(before, i), frameRow(pr, i)), 0.5); };
        double du[12];
        const Vec3* v[4] = {&a.velocity, &a.angular_velocity, &b.velocity, &b.angular_velocity};
        for (int blk = 0; blk < 4; ++blk)
            for (int i = 0; i < 3; ++i) du[3 * blk + i] = vdot(meanRow(i), *v[blk]) * dt;
        const Mat K = tableK(pr.data() + TimoshenkoBeamBond::kStiffness);
        double U = 0;
        for (int i = 0; i < 12; ++i)
            for (int j = 0; j < 12; ++j) U += 0.5 * du[i] * K[i * 12 + j] * du[j];
        CHECK_CLOSE(res.energy.total, U, 1e-10, 0);  // 1e-10: 0.5 u^T K u sums cancelling terms (K u ~ K1 u ~ 1e3 x U/u)
        CHECK_CLOSE(res.energy.total, res.energy.axial + res.energy.twist + res.energy.bending, 1e-14, 0);
        CHECK(res.energy.axial >= 0 && res.energy.twist >= 0 && res.energy.bending >= 0);
        // Two further pure translations with the positions held (the frame does not move): U stays
        // 1/2 u^T K u of the total local displacement, the element being linear.
        double u[12];
        std::copy(du, du + 12, u);
        a.angular_velocity = b.angular_velocity = {0, 0, 0};
        ContactResult r2;
        for (int s = 0; s < 2; ++s) {
            a.velocity = vscale(rng.vec(), 1e-2);
            b.velocity = vscale(rng.vec(), 1e-2);
            r2 = m.calculateForce(a, b, dt, pr.data());
            for (int blk = 0; blk < 4; blk += 2)
                for (int i = 0; i < 3; ++i) u[3 * blk + i] += vdot(frameRow(pr, i), *v[blk]) * dt;
        }
        double U2 = 0;
        for (int i = 0; i < 12; ++i)
            for (int j = 0; j < 12; ++j) U2 += 0.5 * u[i] * K[i * 12 + j] * u[j];
        CHECK_CLOSE(r2.energy.total, U2, 1e-10, 0);
    }
}

static void testPairOrder() {
    // Given the same bond driven with the host pair order (a, b) and (b, a),
    for (FrameRule rule : {FrameRule::Carried, FrameRule::Paper}) {
        const TimoshenkoBeamBond m = model(concreteLike(rule));
        Rng rng;
        ElementData a = element(20, {0, 0, 0}, 1e-3), b = element(7, vscale(vunit({0.1, 0.2, 1.0}), 2e-3), 1.2e-3);
        Props p1(TimoshenkoBeamBond::propertySize()), p2(TimoshenkoBeamBond::propertySize());
        m.initialiseBond(a, b, p1.data());
        m.initialiseBond(b, a, p2.data());
        CHECK(p1 == p2);
        bool same = true;
        for (int s = 0; s < 200; ++s) {
            const double dt = 1e-6;
            a.velocity = vscale(rng.vec(), 1e-3);
            b.velocity = vscale(rng.vec(), 1e-3);
            a.angular_velocity = vscale(rng.vec(), 1.0);
            b.angular_velocity = vscale(rng.vec(), 1.0);
            a.position = vadd(a.position, vscale(a.velocity, dt));
            b.position = vadd(b.position, vscale(b.velocity, dt));
            const ContactResult r1 = m.calculateForce(a, b, dt, p1.data());
            const ContactResult r2 = m.calculateForce(b, a, dt, p2.data());
            same = same && r1.element1.force == r2.element2.force && r1.element1.torque == r2.element2.torque &&
                   r1.element2.force == r2.element1.force && r1.element2.torque == r2.element1.torque &&
                   r1.energy.total == r2.energy.total && p1 == p2;
        }
        // then results map back to the elements bit for bit and the stored state is identical,
        CHECK(same);
        // and the stored frame's e1 points from the smaller id (7) to the larger (20).
        CHECK(vdot(frameRow(p1, 0), vsub(a.position, b.position)) > 0);
    }
}

static void testHertzMindlin() {
    const double E = 30e9, nu = 0.2, rho = 2600, mu = 0.5, mur = 0.05, e = 0.5;
    HertzMindlinContact h;
    h.setup({rho, E, nu, mu, mur, e});
    h.starting();
    const double ri = 1e-3, rj = 1.5e-3, delta = 1e-6, dt = 1e-7;
    const Vec3 n = vunit({1, -2, 0.5});
    const double Estar = E / (2 * (1 - nu * nu)), Rstar = ri * rj / (ri + rj);
    const double Gstar = E / (4 * (2 - nu) * (1 + nu));
    const double mi = rho * 4 / 3 * M_PI * ri * ri * ri, mj = rho * 4 / 3 * M_PI * rj * rj * rj, mstar = mi * mj / (mi + mj);
    const double beta = std::log(e) / std::sqrt(std::log(e) * std::log(e) + M_PI * M_PI);
    const double Sn = 2 * Estar * std::sqrt(Rstar * delta), St = 8 * Gstar * std::sqrt(Rstar * delta);
    const double cn = -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(Sn * mstar);
    const double ct = -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(St * mstar);
    const double Fe = 4.0 / 3.0 * Estar * std::sqrt(Rstar) * std::pow(delta, 1.5);
    auto pair = [&](double dlt) {
        ElementData a = element(3, {0.5, 0.5, 0.5}, ri), b = element(4, {0, 0, 0}, rj);
        b.position = vadd(a.position, vscale(n, ri + rj - dlt));
        return std::make_pair(a, b);
    };
    // Static overlap: Hertz force along n on j, opposite on i, no torque, no dissipation.
    {
        auto [a, b] = pair(delta);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        CHECK(r.in_contact);
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(r.element2.force[c], Fe * n[c], 1e-9, 1e-12 * Fe);  // 1e-9: delta is recovered from positions ~1e-3 m (1e-16 relative -> 1e-13 m on 1e-6 m)
            CHECK_CLOSE(r.element1.force[c], -Fe * n[c], 1e-9, 1e-12 * Fe);
            CHECK(r.element1.dissipative_force[c] == 0 && r.element2.torque[c] == 0);
        }
        // and with the order swapped the same forces land on the same elements.
        std::vector<double> pr2(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r2 = h.calculateForce(b, a, dt, pr2.data());
        CHECK(r2.element1.force == r.element2.force && r2.element2.force == r.element1.force);
        // overlap0 is subtracted: a pair bonded at this overlap does not push.
        pr2[HertzMindlinContact::kOverlap0] = delta * 1.0001;
        CHECK(!h.calculateForce(a, b, dt, pr2.data()).in_contact);
    }
    // Approach with tangential slip below the Coulomb limit: damping repulsive, spring s = u_t dt.
    {
        auto [a, b] = pair(delta);
        const Vec3 t = vunit(vcross(n, {0, 0, 1}));
        const double un = -0.01, utm = 1e-3;
        b.velocity = vadd(vscale(n, un), vscale(t, utm));
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        const double Fn = Fe - cn * un;
        CHECK(!r.sliding);
        CHECK_CLOSE(r.normal_force, Fn, 1e-9, 0);
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(pr[c], utm * dt * t[c], 1e-9, 1e-12 * utm * dt);
            CHECK_CLOSE(r.element2.force[c], Fe * n[c] - St * utm * dt * t[c], 1e-9, 1e-9 * Fe);
            CHECK_CLOSE(r.element2.dissipative_force[c], -cn * un * n[c] - ct * utm * t[c], 1e-9, 1e-9 * Fe);
            // torques about the centres: m_i = l_i n x (-F_t), m_j = (-l_j n) x F_t
            const Vec3 Ft = vadd(vscale(t, -St * utm * dt), vscale(t, -ct * utm));
            const Vec3 ti = vcross(vscale(n, ri - delta / 2), vscale(Ft, -1.0));
            const Vec3 tj = vcross(vscale(n, -(rj - delta / 2)), Ft);
            CHECK_CLOSE(r.element1.torque[c] + r.element1.dissipative_torque[c], ti[c], 1e-9, 1e-12 * vnorm(ti));
            CHECK_CLOSE(r.element2.torque[c] + r.element2.dissipative_torque[c], tj[c], 1e-9, 1e-12 * vnorm(tj));
        }
        CHECK(cn > 0 && ct > 0);
    }
    // Fast slip: Coulomb limit mu F_n, spring reset to -F_t / S_t, no tangential damping.
    {
        auto [a, b] = pair(delta);
        const Vec3 t = vunit(vcross(n, {0, 0, 1}));
        b.velocity = vscale(t, 100.0);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        CHECK(r.sliding);
        Vec3 Ft = vsub(vadd(r.element2.force, r.element2.dissipative_force), vscale(n, r.normal_force));
        CHECK_CLOSE(vnorm(Ft), mu * r.normal_force, 1e-9, 0);
        CHECK_CLOSE(vdot(Ft, t), -mu * r.normal_force, 1e-9, 0);
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(pr[c], -Ft[c] / St, 1e-9, 1e-15);
        // Separation ends the contact and drops the tangential history.
        auto [a2, b2] = pair(-1e-6);
        const HertzMindlinResult r2 = h.calculateForce(a2, b2, dt, pr.data());
        CHECK(!r2.in_contact && pr[0] == 0 && pr[1] == 0 && pr[2] == 0);
    }
    // Rolling without slip (w_j = -(l_i/l_j) w_i: the surfaces move together, no tangential force): the
    // first step's moment on i is the spring's -k_r w_r dt plus the dashpot's -c_r w_r with
    // w_r = w_i - w_j (well below the cap here), and j gets the opposite.
    {
        auto [a, b] = pair(delta);
        const Vec3 t = vunit(vcross(n, {0, 0, 1}));
        const double li = ri - delta / 2, lj = rj - delta / 2;
        a.angular_velocity = vscale(t, 3.0);
        b.angular_velocity = vscale(t, -3.0 * li / lj);
        const double wr = 3.0 * (1.0 + li / lj);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        // 1e-9: the overlap is recovered from positions ~1 mm apart (see the static case above)
        const double kr = 2.25 * Sn * mur * mur * Rstar * Rstar;
        CHECK_CLOSE(r.rolling_stiffness, kr, 1e-9, 0);
        const double Ii = 1.4 * mi * ri * ri, Ij = 1.4 * mj * rj * rj, Ir = Ii * Ij / (Ii + Ij);
        const double cr = -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(kr * Ir);
        CHECK(!r.rolling_sliding && cr > 0);
        const double el = kr * wr * dt, dm = cr * wr;
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(r.element1.torque[c], -el * t[c], 1e-9, 1e-9 * el);
            CHECK_CLOSE(r.element1.dissipative_torque[c], -dm * t[c], 1e-9, 1e-9 * dm);
            CHECK_CLOSE(r.element2.torque[c], el * t[c], 1e-9, 1e-9 * el);
            CHECK_CLOSE(r.element2.dissipative_torque[c], dm * t[c], 1e-9, 1e-9 * dm);
            CHECK_CLOSE(pr[HertzMindlinContact::kRollingMoment + c], -el * t[c], 1e-9, 1e-9 * el);
        }
    }
    CHECK(HertzMindlinContact::offset("rolling_moment") == 4 && HertzMindlinContact::propertySize() == 7);
    CHECK(HertzMindlinContact::offset("shear_displacement") == 0 && HertzMindlinContact::offset("overlap0") == 3);
    CHECK_THROWS(std::out_of_range, HertzMindlinContact::offset("nope"));
    h.stopping();
    h.stopping();
}

static void testHertzMindlinRollingAndTurning() {
    const double E = 30e9, nu = 0.2, rho = 2600, mu = 0.5, mur = 0.5, e = 0.5;
    HertzMindlinContact h;
    h.setup({rho, E, nu, mu, mur, e});
    h.starting();
    const double r = 1e-3, delta = 1e-6;
    const Vec3 n0 = vunit({0.2, 1.0, -0.4});
    const Vec3 t0 = vunit(vcross(n0, {0, 0, 1}));
    const Vec3 centre = {0.01, -0.02, 0.03};
    // A touching pair turning rigidly at W about its centre: positions, velocities W x (x - c), both spins W.
    auto rigid = [&](const Vec3& W, double time, ElementData& a, ElementData& b) {
        const double w = vnorm(W);
        const Vec3 k = w > 0 ? vscale(W, 1.0 / w) : Vec3{1, 0, 0};
        const Vec3 half = vscale(rotate(n0, k, w * time), (r - delta / 2));
        a = element(1, vsub(centre, half), r);
        b = element(2, vadd(centre, half), r);
        a.velocity = vcross(W, vsub(a.position, centre));
        b.velocity = vcross(W, vsub(b.position, centre));
        a.angular_velocity = b.angular_velocity = W;
    };
    const double dt = 1e-7;
    const int steps = 2000;
    // Rigid rotation about n, about a tangent and about a general axis: no rolling moment ever (w_i - w_j
    // is exactly 0), and the tangential spring stays at the round-off of u = W x n (d - l_i - l_j), whose
    // terms are ~|W| r: |s| < steps dt 1e-13 |W| r.
    for (const Vec3& W : {vscale(n0, 400.0), vscale(t0, 400.0), Vec3{150.0, -300.0, 200.0}}) {
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        double worst = 0;
        for (int k = 0; k < steps; ++k) {
            ElementData a, b;
            rigid(W, k * dt, a, b);
            const HertzMindlinResult res = h.calculateForce(a, b, dt, pr.data());
            CHECK(res.in_contact && !res.rolling_sliding);
            for (int c = 0; c < 3; ++c) CHECK(pr[HertzMindlinContact::kRollingMoment + c] == 0.0);
            worst = std::max(worst, vnorm({pr[0], pr[1], pr[2]}));
        }
        CHECK(worst < steps * dt * 1e-13 * vnorm(W) * r);
    }
    // Stored spring and rolling moment carried by a rigid turn: about n each step turns both exactly (the
    // two carried vectors equal the vectors rotated by W dt k, to the round-off of k exact rotations: 1e-12);
    // about a general axis their lengths hold (1e-12) and they follow the pair to the second-order error of
    // the projection into the new tangent plane, steps (W dt)^2 = 3e-6 here: 1e-5.
    for (const Vec3& W : {vscale(n0, 400.0), Vec3{150.0, -300.0, 200.0}}) {
        const Vec3 s0 = vscale(t0, 1e-9), m0 = vscale(vcross(n0, t0), 1e-7);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        for (int c = 0; c < 3; ++c) {
            pr[c] = s0[c];
            pr[HertzMindlinContact::kRollingMoment + c] = m0[c];
        }
        ElementData a, b;
        for (int k = 1; k <= steps; ++k) {
            rigid(W, k * dt, a, b);
            const HertzMindlinResult res = h.calculateForce(a, b, dt, pr.data());
            CHECK(!res.rolling_sliding && !res.sliding);  // 1e-7 N m is below the cap mu_r R* F_n (~1e-4 N m)
        }
        const double w = vnorm(W);
        const Vec3 s = {pr[0], pr[1], pr[2]};
        const Vec3 m = {pr[4], pr[5], pr[6]};
        const Vec3 sTurned = rotate(s0, vscale(W, 1.0 / w), w * steps * dt), mTurned = rotate(m0, vscale(W, 1.0 / w), w * steps * dt);
        const bool aboutN = vnorm(vcross(W, n0)) == 0;
        const double tol = aboutN ? 1e-12 : 1e-5;
        // the spring also takes u dt each step, u the round-off of terms ~|W| r (a few 1e-16 of them)
        const double slip = steps * dt * 4e-16 * w * r;
        CHECK_CLOSE(vnorm(s), vnorm(s0), 1e-12, slip);
        CHECK_CLOSE(vnorm(m), vnorm(m0), 1e-12, 0);
        CHECK(vnorm(vsub(s, sTurned)) < tol * vnorm(s0) + slip);
        CHECK(vnorm(vsub(m, mTurned)) < tol * vnorm(m0));
    }
    // A pair with opposite spins about a tangent (pure relative rolling, no slip, centres held), both free
    // to turn (leap-frog, I = 2/5 m r^2): the rolling moment decelerates the relative rolling at the cap, it
    // stops, the spring unloads once (the elastic recovery of at most cap / k_r) and the dashpot damps the
    // rocking. The moment never exceeds mu_r R* F_n (1e-12: a rounding of the scaling), the relative rolling
    // changes sign only a rocking half-period (~290 steps here) or more apart, never from one step to the next
    // (EDEM's constant torque flipped it every step once |w| < mu_r F_n r dt / I), and it ends below 1e-6 of its
    // start (the rocking decays as exp(-zeta w t) with zeta w t ~ 40 by the end: far below 1e-6; the bound
    // leaves room for the slower first, plastic phase).
    {
        ElementData a = element(1, vsub(centre, vscale(n0, r - delta / 2)), r), b = element(2, vadd(centre, vscale(n0, r - delta / 2)), r);
        const double m = rho * 4.0 / 3.0 * M_PI * r * r * r, I = 0.4 * m * r * r, dt2 = 5e-8;
        a.mass = b.mass = m;
        a.angular_velocity = vscale(t0, 1000.0);
        b.angular_velocity = vscale(t0, -1000.0);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const double w0 = 2000.0;
        double previous = w0, worstRatio = 0, last = w0;
        long lastFlip = -100000, closestFlips = 100000, flips = 0;
        const long total = 60000;
        for (long k = 0; k < total; ++k) {
            const HertzMindlinResult res = h.calculateForce(a, b, dt2, pr.data());
            const Vec3 Ti = vadd(res.element1.torque, res.element1.dissipative_torque);
            const Vec3 Tj = vadd(res.element2.torque, res.element2.dissipative_torque);
            worstRatio = std::max(worstRatio, vnorm(Ti) / (mur * r / 2 * res.normal_force));
            a.angular_velocity = vadd(a.angular_velocity, vscale(Ti, dt2 / I));
            b.angular_velocity = vadd(b.angular_velocity, vscale(Tj, dt2 / I));
            const double wr = vdot(vsub(a.angular_velocity, b.angular_velocity), t0);
            if (wr * previous < 0 && std::fabs(previous) > 1e-9 * w0) {
                closestFlips = std::min(closestFlips, k - lastFlip);
                lastFlip = k;
                ++flips;
            }
            previous = wr;
            last = vnorm(vsub(a.angular_velocity, b.angular_velocity));
        }
        CHECK(worstRatio <= 1.0 + 1e-12);
        CHECK(flips >= 1 && closestFlips > 100);
        CHECK(last < 1e-6 * w0);
    }
    h.stopping();
}

static void testHertzMindlinTwoMaterials() {
    // A steel ball (i) on a rubber membrane particle (j): the moduli differ by 2e4, so the mixed E* is far
    // from either one-material E* (a test with the wrong pairing misses by a factor of ~2 or more).
    const ContactMaterial steel{7850, 200e9, 0.3, 0.6, 0.02, 0.8}, rubber{1100, 10e6, 0.45, 0.9, 0.1, 0.4};
    HertzMindlinContact h;
    h.setup(steel, rubber);
    h.starting();
    CHECK(h.mixed());
    const double ri = 0.04, rj = 0.025, dt = 1e-6;
    const double Estar = 1.0 / ((1 - 0.3 * 0.3) / 200e9 + (1 - 0.45 * 0.45) / 10e6);
    const double Gstar = 1.0 / (2 * (2 - 0.3) * (1 + 0.3) / 200e9 + 2 * (2 - 0.45) * (1 + 0.45) / 10e6);
    const double Rstar = ri * rj / (ri + rj);
    const double rubberOnRubber = 10e6 / (2 * (1 - 0.45 * 0.45)), steelOnSteel = 200e9 / (2 * (1 - 0.3 * 0.3));
    CHECK(Estar > 1.9 * rubberOnRubber && Estar < 1e-3 * steelOnSteel);
    CHECK_CLOSE(h.effectiveYoung(), Estar, 1e-15, 0);
    CHECK_CLOSE(h.effectiveShear(), Gstar, 1e-15, 0);
    CHECK(h.friction() == 0.6 && h.rollingFriction() == 0.02 && h.restitution() == 0.4);
    const Vec3 n = vunit({0.3, -0.2, 1.0});
    auto pair = [&](double dlt) {
        ElementData a = element(7, {0.1, 0.2, 0.3}, ri), b = element(2, {0, 0, 0}, rj);
        b.position = vadd(a.position, vscale(n, ri + rj - dlt));
        return std::make_pair(a, b);
    };
    // Hertz at rest: F = 4/3 E* sqrt(R*) delta^1.5 of the overlap the core measured (the positions' round-off
    // stays out of it): a few roundings, 1e-12.
    for (double delta : {1e-7, 3e-5, 4e-4}) {
        auto [a, b] = pair(delta);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        CHECK(r.in_contact);
        CHECK_CLOSE(r.overlap, delta, 1e-9, 0);
        const double Fe = 4.0 / 3.0 * Estar * std::sqrt(Rstar) * std::pow(r.overlap, 1.5);
        CHECK_CLOSE(r.normal_force, Fe, 1e-12, 0);
        CHECK_CLOSE(vdot(r.element1.force, n), -Fe, 1e-12, 0);
    }
    // Symmetric in the two materials: setup(b, a) with the elements passed the other way round gives the
    // same loads on the same bodies, bit for bit, also when sliding, damped and spinning.
    {
        HertzMindlinContact h2;
        h2.setup(rubber, steel);
        h2.starting();
        auto [a, b] = pair(2e-5);
        a.mass = b.mass = 0;  // masses from each element's own density
        a.velocity = {0.01, -0.3, 0.02};
        b.velocity = {-0.2, 0.1, 0.0};
        a.angular_velocity = {1.0, 2.0, -3.0};
        b.angular_velocity = {-0.5, 0.0, 4.0};
        for (int step = 0; step < 2; ++step) {
            std::vector<double> p1(HertzMindlinContact::propertySize(), 0.0), p2 = p1;
            const HertzMindlinResult r1 = h.calculateForce(a, b, dt, p1.data());
            const HertzMindlinResult r2 = h2.calculateForce(b, a, dt, p2.data());
            CHECK(r1.element1.force == r2.element2.force && r1.element2.force == r2.element1.force);
            CHECK(r1.element1.torque == r2.element2.torque && r1.element2.dissipative_torque == r2.element1.dissipative_torque);
            CHECK(r1.element1.dissipative_force == r2.element2.dissipative_force && p1 == p2);
            CHECK(r1.sliding == r2.sliding);
            a.velocity = {0.0, -1e-4, 0.0};  // second pass: sticking
        }
        // each element keeps its own density: m* of 7850 and 1100 kg/m^3 in the normal dashpot (e = 0.4)
        auto [c, d] = pair(2e-5);
        c.mass = d.mass = 0;
        d.velocity = vscale(n, -0.05);
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(c, d, dt, pr.data());
        const double mi = 7850 * 4.0 / 3.0 * M_PI * ri * ri * ri, mj = 1100 * 4.0 / 3.0 * M_PI * rj * rj * rj;
        const double beta = std::log(0.4) / std::sqrt(std::log(0.4) * std::log(0.4) + M_PI * M_PI);
        const double Sn = 2 * Estar * std::sqrt(Rstar * r.overlap);
        const double cn = -2 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(Sn * mi * mj / (mi + mj));
        CHECK_CLOSE(r.normal_force, 4.0 / 3.0 * Estar * std::sqrt(Rstar) * std::pow(r.overlap, 1.5) + cn * 0.05, 1e-12, 0);
    }
    // Sliding holds the smaller friction (0.6, steel's), the rolling moment's cap the smaller mu_r (0.02).
    {
        auto [a, b] = pair(2e-5);
        const Vec3 t = vunit(vcross(n, {0, 0, 1}));
        b.velocity = vscale(t, 10.0);
        a.angular_velocity = vscale(t, 5e4);  // fast enough to take the rolling moment to its cap at once
        std::vector<double> pr(HertzMindlinContact::propertySize(), 0.0);
        const HertzMindlinResult r = h.calculateForce(a, b, dt, pr.data());
        CHECK(r.sliding && r.rolling_sliding);
        const Vec3 Ft = vsub(vadd(r.element2.force, r.element2.dissipative_force), vscale(n, r.normal_force));
        CHECK_CLOSE(vnorm(Ft), 0.6 * r.normal_force, 1e-12, 0);
        const Vec3 elastic = vcross(vscale(n, ri - r.overlap / 2), vscale(Ft, -1.0));  // sliding: all of Ft is elastic
        const Vec3 roll = vsub(vadd(r.element1.torque, r.element1.dissipative_torque), elastic);
        CHECK_CLOSE(vnorm(roll), 0.02 * Rstar * r.normal_force, 1e-12, 0);
    }
    // Identical materials: exactly the one-material law, every bit, on a general state.
    {
        HertzMindlinContact one, two;
        one.setup(rubber);
        two.setup(rubber, rubber);
        one.starting();
        two.starting();
        CHECK(!two.mixed());
        auto [a, b] = pair(3e-5);
        b.velocity = {0.1, -0.05, 0.2};
        a.angular_velocity = {0.0, 1.0, 2.0};
        std::vector<double> p1(HertzMindlinContact::propertySize(), 0.0), p2 = p1;
        for (int step = 0; step < 3; ++step) {
            const HertzMindlinResult r1 = one.calculateForce(a, b, dt, p1.data());
            const HertzMindlinResult r2 = two.calculateForce(a, b, dt, p2.data());
            CHECK(r1.element1.force == r2.element1.force && r1.element2.torque == r2.element2.torque);
            CHECK(r1.element1.dissipative_torque == r2.element1.dissipative_torque && r1.normal_force == r2.normal_force);
            CHECK(p1 == p2);
        }
    }
    // Bad second material: named as contact2.<key>; bad first as contact.<key>.
    {
        HertzMindlinContact bad;
        ContactMaterial slick = rubber;
        slick.friction = -0.1;
        try {
            bad.setup(steel, slick);
            CHECK(false);
        } catch (const ParameterError& e) {
            CHECK(e.key() == "contact2.friction");
        }
        try {
            bad.setup(slick, steel);
            CHECK(false);
        } catch (const ParameterError& e) {
            CHECK(e.key() == "contact.friction");
        }
    }
    h.stopping();
}

static void testPlaneContact() {
    // Two materials (particle 70 GPa / 0.25, platen 200 GPa / 0.3), e = 1e-4 (the paper's platens).
    const double Ep = 70e9, np = 0.25, Ew = 200e9, nw = 0.3, mu = 1.0, e = 1e-4;
    PlaneContact pc;
    CHECK_THROWS(std::logic_error, pc.starting());
    pc.setup({Ep, np, Ew, nw, mu, e});
    pc.starting();
    const double r = 2e-3, m = 2700 * 4.0 / 3.0 * M_PI * r * r * r, dt = 1e-7;
    const Vec3 n = vunit({0.3, -0.2, 1.0});
    const Vec3 t = vunit(vcross(n, {1, 0, 0}));
    const double Estar = 1.0 / ((1 - np * np) / Ep + (1 - nw * nw) / Ew);
    const double G = 0.5 * (Ep / (2 * (1 + np)) + Ew / (2 * (1 + nw))), nu = 0.5 * (np + nw);
    const double le = std::log(e), zeta = std::sqrt(5.0 / 6.0) * -le / std::sqrt(le * le + M_PI * M_PI);
    CHECK_CLOSE(zeta, 0.86399, 1e-4, 0);  // sqrt(5/6) |beta(1e-4)| = 0.864 (docs/uniaxial.md)
    Plane w;
    w.point = {0.01, 0.02, -0.03};
    w.normal = n;
    auto particle = [&](double delta) {
        ElementData a = element(5, vadd(w.point, vadd(vscale(n, r - delta), vscale(t, 3e-3))), r);
        a.mass = m;
        return a;
    };
    const double d1 = 2e-6, d2 = 3e-6;
    auto hertz = [&](double d) { return 4.0 / 3.0 * Estar * std::sqrt(r * d) * d; };
    auto kn = [&](double d) { return 2 * Estar * std::sqrt(r * d); };
    auto ks = [&](double d) { return 4 * G / (2 - nu) * std::sqrt(r * d); };
    // Static overlap: Hertz force along n (R* = r), the opposite on the plane, no torque.
    {
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        const PlaneContactResult res = pc.calculateForce(particle(d1), w, dt, pr.data());
        CHECK(res.in_contact && !res.sliding);
        CHECK_CLOSE(res.overlap, d1, 1e-9, 0);  // recovered from positions ~1e-2 m: 1e-16 x 1e-2 on 2e-6
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(res.particle.force[c], hertz(d1) * n[c], 1e-8, 1e-12 * hertz(d1));
            CHECK(res.particle.dissipative_force[c] == 0 && res.particle.torque[c] == 0);
            CHECK(res.plane_force[c] == -res.particle.force[c]);
        }
    }
    // Approach and slip below the Coulomb limit: dashpots 2 zeta sqrt(m k), F_s = -k_s u_t dt;
    // the moment of the tangential force about the centre has the lever h = r - delta.
    {
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        ElementData a = particle(d1);
        const double un = -0.02, utm = 1e-3;
        a.velocity = vadd(vscale(n, un), vscale(t, utm));
        const PlaneContactResult res = pc.calculateForce(a, w, dt, pr.data());
        const double cn = 2 * zeta * std::sqrt(m * kn(d1)), cs = 2 * zeta * std::sqrt(m * ks(d1));
        CHECK(!res.sliding);
        CHECK_CLOSE(res.normal_force, hertz(d1) - cn * un, 1e-8, 0);
        const Vec3 Ft = vadd(vscale(t, -ks(d1) * utm * dt), vscale(t, -cs * utm));
        const Vec3 M = vcross(vscale(n, -(r - d1)), Ft);
        for (int c = 0; c < 3; ++c) {
            CHECK_CLOSE(pr[c], -ks(d1) * utm * dt * t[c], 1e-8, 1e-12 * ks(d1) * utm * dt);
            CHECK_CLOSE(res.particle.dissipative_force[c], -cn * un * n[c] - cs * utm * t[c], 1e-8, 1e-9 * hertz(d1));
            CHECK_CLOSE(res.particle.torque[c] + res.particle.dissipative_torque[c], M[c], 1e-8, 1e-12 * vnorm(M));
        }
        // Incremental: a second step at a larger overlap adds k_s(d2) u_t dt to the stored force
        // (a secant spring would give k_s(d2) x the whole displacement).
        ElementData b = particle(d2);
        b.velocity = vscale(t, utm);
        pc.calculateForce(b, w, dt, pr.data());
        for (int c = 0; c < 3; ++c)
            CHECK_CLOSE(pr[c], -(ks(d1) + ks(d2)) * utm * dt * t[c], 1e-8, 1e-12 * ks(d2) * utm * dt);
    }
    // The spin moves the contact point with the lever r; a spin about n turns the stored force by
    // half a step's angle, to first order (F_s - F_s x (dt/2 w n)).
    {
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        ElementData a = particle(d1);
        const Vec3 s = vcross(n, t);
        const double wt = 0.7;
        a.angular_velocity = vscale(s, wt);  // w x n = wt s x n = wt t: slip -r wt t
        pc.calculateForce(a, w, dt, pr.data());
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(pr[c], ks(d1) * r * wt * dt * t[c], 1e-8, 1e-12 * ks(d1) * r * wt * dt);
        const Vec3 F0 = {pr[0], pr[1], pr[2]};
        ElementData b = particle(d1);
        const double wn = 50.0;
        b.angular_velocity = vscale(n, wn);
        pc.calculateForce(b, w, dt, pr.data());
        const Vec3 F1 = vsub(F0, vcross(F0, vscale(n, 0.5 * dt * wn)));
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(pr[c], F1[c], 1e-12, 1e-15 * vnorm(F0));
    }
    // A moving plane: only the relative velocity counts.
    {
        std::vector<double> pr1(PlaneContact::propertySize(), 0.0), pr2(PlaneContact::propertySize(), 0.0);
        ElementData a = particle(d1);
        a.velocity = {0.1, -0.2, 0.05};
        Plane w2 = w;
        w2.velocity = {0.3, 0.1, -0.4};
        const PlaneContactResult r1 = pc.calculateForce(a, w2, dt, pr1.data());
        ElementData b = a;
        b.velocity = vsub(a.velocity, w2.velocity);
        const PlaneContactResult r2 = pc.calculateForce(b, w, dt, pr2.data());
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(r1.plane_force[c], r2.plane_force[c], 1e-12, 1e-18);
    }
    // Fast slip: the elastic force holds mu Fn, no tangential dashpot; separation drops it.
    {
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        ElementData a = particle(d1);
        a.velocity = vscale(t, 50.0);
        const PlaneContactResult res = pc.calculateForce(a, w, dt, pr.data());
        CHECK(res.sliding);
        const Vec3 Fs = {pr[0], pr[1], pr[2]};
        CHECK_CLOSE(vnorm(Fs), mu * res.normal_force, 1e-12, 0);
        CHECK_CLOSE(vdot(Fs, t), -mu * res.normal_force, 1e-12, 0);
        const Vec3 tang = vsub(vadd(res.particle.force, res.particle.dissipative_force), vscale(n, res.normal_force));
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(tang[c], Fs[c], 1e-9, 1e-12 * res.normal_force);
        const PlaneContactResult gone = pc.calculateForce(particle(-1e-7), w, dt, pr.data());
        CHECK(!gone.in_contact && pr[0] == 0 && pr[1] == 0 && pr[2] == 0 && gone.plane_force[2] == 0);
    }
    // Fast separation: the dashpot would pull, the normal force is clipped at zero (no pull).
    {
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        ElementData a = particle(d1);
        a.velocity = vscale(n, 100.0);
        const PlaneContactResult res = pc.calculateForce(a, w, dt, pr.data());
        CHECK(res.in_contact && res.normal_force == 0);
        for (int c = 0; c < 3; ++c) CHECK_CLOSE(res.plane_force[c], 0.0, 0, 1e-12 * hertz(d1));
    }
    // Stored elastic energy against hand values: E_p = E_w = 2 GPa, nu = 0 (E* = 1 GPa, G = 1 GPa,
    // k_s = 2 GPa sqrt(r delta)), r = 10 mm, delta = 0.1 mm: Hertz (8/15) E* sqrt(r) delta^2.5 =
    // 8/1500 J; k_s = 2e6 N/m, F_n = (4/3) E* sqrt(r delta) delta = 400/3 N. A slip of 1 m/s for
    // 1e-5 s stores F_s = 20 N, 20^2 / (2 k_s) = 1e-4 J; 100 m/s is capped at mu F_n = 400/3 N:
    // (400/3)^2 / 4e6 = 1/225 J. Apart: 0. (delta = 0.01 - 0.0099 carries ~1e-14 relative.)
    {
        PlaneContact q;
        q.setup({2e9, 0.0, 2e9, 0.0, 1.0, 1.0});
        q.starting();
        Plane flat;  // through the origin, normal +z
        ElementData a = element(3, {0.0, 0.0, 0.0099}, 0.01);
        a.mass = 1.0;
        std::vector<double> pr(PlaneContact::propertySize(), 0.0);
        a.velocity = {1.0, 0.0, 0.0};
        const PlaneContactResult stick = q.calculateForce(a, flat, 1e-5, pr.data());
        CHECK(!stick.sliding);
        CHECK_CLOSE(stick.normal_force, 400.0 / 3.0, 1e-10, 0);
        CHECK_CLOSE(pr[0], -20.0, 1e-10, 0);
        CHECK_CLOSE(stick.elastic_energy, 8.0 / 1500.0 + 1e-4, 1e-10, 0);
        std::fill(pr.begin(), pr.end(), 0.0);
        a.velocity = {100.0, 0.0, 0.0};
        const PlaneContactResult slide = q.calculateForce(a, flat, 1e-5, pr.data());
        CHECK(slide.sliding);
        CHECK_CLOSE(slide.elastic_energy, 8.0 / 1500.0 + 1.0 / 225.0, 1e-10, 0);
        a.velocity = {0.0, 0.0, 0.0};
        std::fill(pr.begin(), pr.end(), 0.0);
        CHECK_CLOSE(q.calculateForce(a, flat, 1e-5, pr.data()).elastic_energy, 8.0 / 1500.0, 1e-10, 0);
        a.position[2] = 0.0101;
        CHECK(q.calculateForce(a, flat, 1e-5, pr.data()).elastic_energy == 0.0);
        q.stopping();
    }
    // Parameter keys.
    auto bad = [&](const std::function<void(PlaneMaterial&)>& edit, const std::string& key) {
        PlaneMaterial pm{Ep, np, Ew, nw, mu, e};
        edit(pm);
        PlaneContact q;
        bool ok = false;
        try {
            q.setup(pm);
        } catch (const ParameterError& err) {
            ok = err.key() == key && std::string(err.what()).rfind(key + " = ", 0) == 0;
        }
        CHECK(ok && !q.isSetUp());
    };
    bad([](PlaneMaterial& q) { q.particle_young = 0; }, "plane.particle_young");
    bad([](PlaneMaterial& q) { q.particle_poisson = 0.5; }, "plane.particle_poisson");
    bad([](PlaneMaterial& q) { q.plane_young = INFINITY; }, "plane.plane_young");
    bad([](PlaneMaterial& q) { q.plane_poisson = -0.1; }, "plane.plane_poisson");
    bad([](PlaneMaterial& q) { q.friction = -1; }, "plane.friction");
    bad([](PlaneMaterial& q) { q.restitution = 0; }, "plane.restitution");
    bad([](PlaneMaterial& q) { q.restitution = 1.5; }, "plane.restitution");
    CHECK_THROWS(std::logic_error, pc.setup({Ep, np, Ew, nw, mu, e}));
    CHECK(PlaneContact::offset("shear_force") == PlaneContact::kShearForce);
    CHECK_THROWS(std::out_of_range, PlaneContact::offset("nope"));
    CHECK(restitutionBeta(1.0) == 0.0 && restitutionBeta(0.5) < 0);
    pc.stopping();
}

static void testPropertiesAndLifeCycle() {
    const auto& decl = TimoshenkoBeamBond::contactProperties();
    int total = 0;
    for (const auto& d : decl) {
        CHECK(TimoshenkoBeamBond::offset(d.name) == total);
        total += d.elements;
    }
    CHECK(total == TimoshenkoBeamBond::propertySize());
    CHECK(TimoshenkoBeamBond::offset("frame") == TimoshenkoBeamBond::kFrame);
    CHECK(TimoshenkoBeamBond::offset("force_local") == TimoshenkoBeamBond::kForceLocal);
    CHECK(TimoshenkoBeamBond::offset("length0") == TimoshenkoBeamBond::kLength0);
    CHECK(TimoshenkoBeamBond::offset("stiffness") == TimoshenkoBeamBond::kStiffness);
    CHECK(TimoshenkoBeamBond::offset("section") == TimoshenkoBeamBond::kSection);
    CHECK(TimoshenkoBeamBond::offset("strength") == TimoshenkoBeamBond::kStrength);
    CHECK(TimoshenkoBeamBond::offset("overlap0") == TimoshenkoBeamBond::kOverlap0);
    CHECK(TimoshenkoBeamBond::offset("failure") == TimoshenkoBeamBond::kFailure);
    CHECK(TimoshenkoBeamBond::offset("stress") == TimoshenkoBeamBond::kStress);
    CHECK(TimoshenkoBeamBond::offset("release") == TimoshenkoBeamBond::kRelease);
    CHECK(TimoshenkoBeamBond::offset("release_stiffness") == TimoshenkoBeamBond::kReleaseStiffness);
    CHECK_THROWS(std::out_of_range, TimoshenkoBeamBond::offset("forces"));
    TimoshenkoBeamBond m;
    CHECK_THROWS(std::logic_error, m.starting());
    Props pr(TimoshenkoBeamBond::propertySize());
    CHECK_THROWS(std::logic_error, m.initialiseBond(element(1, {0, 0, 0}, 1e-3), element(2, {2e-3, 0, 0}, 1e-3), pr.data()));
    m.setup(concreteLike());
    m.starting();
    CHECK(m.isRunning());
    CHECK_THROWS(std::logic_error, m.setup(concreteLike()));
    m.stopping();
    m.stopping();
    CHECK(!m.isRunning());
    m.setup(concreteLike());  // allowed again between runs
    // Bonding range: |x_b - x_a| <= eta (r_a + r_b), eta = 1.1.
    CHECK(m.withinBondingRange(element(1, {0, 0, 0}, 1e-3), element(2, {2.2e-3 * (1 - 1e-12), 0, 0}, 1e-3)));
    CHECK(!m.withinBondingRange(element(1, {0, 0, 0}, 1e-3), element(2, {2.2e-3 * (1 + 1e-12), 0, 0}, 1e-3)));
    // Creation: overlap0 and the section of an absolute radius.
    m.initialiseBond(element(1, {0, 0, 0}, 1e-3), element(2, {1.9e-3, 0, 0}, 1e-3), pr.data());
    CHECK_CLOSE(pr[TimoshenkoBeamBond::kOverlap0], 0.1e-3, 1e-12, 0);
    CHECK(pr[TimoshenkoBeamBond::kSection] == 1e-3);
    BondParameters p = concreteLike();
    p.radius = 0.25e-3;
    p.radius_multiplier = 0.5;  // ignored when radius > 0
    m.setup(p);
    m.initialiseBond(element(1, {0, 0, 0}, 1e-3), element(2, {2.3e-3, 0, 0}, 1e-3), pr.data());
    CHECK(pr[TimoshenkoBeamBond::kSection] == 0.25e-3 && pr[TimoshenkoBeamBond::kOverlap0] == 0);
    p.radius = 0;
    m.setup(p);
    m.initialiseBond(element(1, {0, 0, 0}, 1e-3), element(2, {2.3e-3, 0, 0}, 0.8e-3), pr.data());
    CHECK_CLOSE(pr[TimoshenkoBeamBond::kSection], 0.4e-3, 1e-15, 0);
}


// ------------------------------------------------------------------ harness (section 4)

// A free sphere under a constant force and gravity: leap-frog positions are the exact parabola
// x0 + u0 t + a t^2 / 2 when v starts at u0 - a dt / 2 (the n-1/2 value), at every step (1e-12
// relative: ~1e-15 rounding per step over 1000 steps); v_N = v_-1/2 + N a dt; the accumulated work
// equals the kinetic energy gained (1e-12), and leapfrogWork from the end states equals both.
static void testLeapfrogFreeSphere() {
    const double m = 2.5, I = 0.1, dt = 1e-3;
    const double F[3] = {3.0, -1.0, 0.5}, M[3] = {0, 0, 0}, g[3] = {0.0, 0.0, -9.81};
    const double u0[3] = {0.2, 0.0, 1.0};
    double a[3], x[3] = {1.0, 2.0, 3.0}, v[3], w[3] = {0, 0, 0}, x0[3], v0[3];
    for (int c = 0; c < 3; c++) {
        a[c] = F[c] / m + g[c];
        v[c] = u0[c] - 0.5 * a[c] * dt;
        x0[c] = x[c];
        v0[c] = v[c];
    }
    const double K0 = kineticEnergy(m, I, v, w);
    StepPower power;
    const int N = 1000;
    double worst = 0.0;
    for (int n = 1; n <= N; n++) {
        leapfrogSphere(x, v, w, nullptr, F, M, F, M, m, I, 0, g, 0.0, dt, power);
        const double t = n * dt;
        for (int c = 0; c < 3; c++) {
            const double exact = x0[c] + u0[c] * t + 0.5 * a[c] * t * t;
            worst = std::max(worst, std::abs(x[c] - exact) / std::max(1.0, std::abs(exact)));
        }
    }
    CHECK(worst <= 1e-12);
    for (int c = 0; c < 3; c++) CHECK_CLOSE(v[c], v0[c] + N * a[c] * dt, 1e-12, 1e-15);
    const double dK = kineticEnergy(m, I, v, w) - K0;
    CHECK_CLOSE(power.work, dK, 1e-12, 0.0);
    CHECK(power.dissipated == 0.0);
    double load[3], dx[3], dv[3];
    for (int c = 0; c < 3; c++) {
        load[c] = F[c] + m * g[c];
        dx[c] = x[c] - x0[c];
        dv[c] = v[c] - v0[c];
    }
    CHECK_CLOSE(leapfrogWork(1, load, dx, dv, dt), power.work, 1e-12, 0.0);
    EnergyBalance balance;
    balance.kinetic0 = K0;
    balance.addStep(power.work, power.dissipated);
    CHECK_CLOSE(balance.remainder(balance.external_work, kineticEnergy(m, I, v, w), 0.0, 0.0), 0.0, 0.0, 1e-12 * power.work);
}

// Non-viscous damping: a load along the motion is scaled by (1 - alpha), against it by (1 + alpha),
// exactly (alpha = 0.5: halved / 1.5 times); gravity is not damped; blocked components keep their
// velocity (translation and rotation bits separately); dampingAt switches off at `until`. With
// damping on, the measured dissipation closes the balance W + K0 - K to 1e-12 of the work.
static void testLeapfrogDamping() {
    CHECK(nonViscousDamping(4.0, 1.0, 0.5) == 2.0);
    CHECK(nonViscousDamping(4.0, -1.0, 0.5) == 6.0);
    CHECK(nonViscousDamping(-4.0, -1.0, 0.5) == -2.0);
    CHECK(nonViscousDamping(4.0, 0.0, 0.5) == 4.0);
    CHECK(dampingAt(0.5, 0.1, 0.2) == 0.5 && dampingAt(0.5, 0.2, 0.2) == 0.0 && dampingAt(0.0, 0.0, 1.0) == 0.0);
    const double m = 2.0, I = 0.5, dt = 0.01, g0[3] = {0, 0, 0};
    {   // sphere at rest, force along x: accelerates at F (1 - alpha) / m
        double x[3] = {0, 0, 0}, v[3] = {0, 0, 0}, w[3] = {0, 0, 0};
        const double F[3] = {4.0, 0, 0}, M[3] = {0, 0, 1.0}, Z[3] = {0, 0, 0};
        StepPower p;
        leapfrogSphere(x, v, w, nullptr, F, M, Z, Z, m, I, 0, g0, 0.5, dt, p);
        CHECK(v[0] == 2.0 / m * dt);
        CHECK(w[2] == 0.5 / I * dt);
        CHECK(x[0] == v[0] * dt);
        // loss of the damped half on the mid-step velocity: (F - F_d) v_mid dt + (M - M_d) w_mid dt
        CHECK_CLOSE(p.dissipated, 2.0 * 0.5 * v[0] * dt + 0.5 * 0.5 * w[2] * dt, 1e-15, 0.0);
        CHECK(p.work == 0.0);
    }
    {   // moving against the force: 1.5 F; gravity undamped
        double x[3] = {0, 0, 0}, v[3] = {-1.0, 0, 0}, w[3] = {0, 0, 0};
        const double F[3] = {4.0, 0, 0}, Z[3] = {0, 0, 0}, g[3] = {0, 0, -10.0};
        StepPower p;
        leapfrogSphere(x, v, w, nullptr, F, Z, Z, Z, m, I, 0, g, 0.5, dt, p);
        CHECK(v[0] == -1.0 + (6.0 / m) * dt);
        CHECK(v[2] == -10.0 * dt);
    }
    {   // blocked x and rotation about z: they keep their velocities; x still moves with v
        double x[3] = {0, 0, 0}, v[3] = {0.3, 0, 0}, w[3] = {0, 0, 2.0}, q[4] = {1, 0, 0, 0};
        const double F[3] = {4.0, 4.0, 0}, M[3] = {1.0, 0, 1.0}, Z[3] = {0, 0, 0};
        StepPower p;
        leapfrogSphere(x, v, w, q, F, M, Z, Z, m, I, 0x01 | 0x20, g0, 0.0, dt, p);
        CHECK(v[0] == 0.3 && w[2] == 2.0);
        CHECK(v[1] == 4.0 / m * dt && w[0] == 1.0 / I * dt);
        CHECK(x[0] == 0.3 * dt);
    }
    {   // a blocked component that moves (a node a wall carries), damped: no loss booked on it
        double x[3] = {0, 0, 0}, v[3] = {0, 0, -0.3}, w[3] = {0, 0, 0};
        const double F[3] = {0, 0, 4.0}, Z[3] = {0, 0, 0};
        StepPower p;
        leapfrogSphere(x, v, w, nullptr, F, Z, Z, Z, m, I, 0x04, g0, 0.7, dt, p);
        CHECK(v[2] == -0.3 && x[2] == -0.3 * dt);
        CHECK(p.dissipated == 0.0 && p.dissipated_ahead == 0.0);
    }
    {   // a damped sphere driven by a constant external force: measured loss closes the balance
        double x[3] = {0, 0, 0}, v[3] = {0.5, -0.2, 0}, w[3] = {0.1, 0, 0};
        const double F[3] = {-1.0, 2.0, 0.5}, M[3] = {0.3, 0, -0.2}, g[3] = {0, 0, -9.81};
        const double K0 = kineticEnergy(m, I, v, w);
        StepPower p;
        for (int n = 0; n < 500; n++) leapfrogSphere(x, v, w, nullptr, F, M, F, M, m, I, 0, g, 0.7, dt, p);
        CHECK(p.dissipated > 0.0);
        CHECK_CLOSE(p.work + K0 - kineticEnergy(m, I, v, w) - p.dissipated, 0.0, 0.0, 1e-12 * std::abs(p.work));
    }
}

// The energy columns' instant: a sphere under constant loads and gravity, damped (the damped load
// switches as v changes sign) and undamped. The whole-step kinetic energy of the last step is that of
// the exact parabola's velocity at the instant of its forces (1e-12); the work and dissipation up to
// that instant (running sums less the last step's *_ahead parts) close the balance against the given
// (n-1/2) velocities with the remainder -(m |a|^2 + I |alpha|^2) dt^2 / 8 of the last step's
// accelerations, to 1e-6 of it (round-off): a bounded second-order term, not one that grows with the steps.
static void testLeapfrogWholeStepEnergy() {
    const double m = 2.5, I = 0.1, dt = 1e-3;
    const double F[3] = {3.0, -1.0, 0.5}, M[3] = {0.2, 0.0, -0.4}, g[3] = {0.0, 0.0, -9.81};
    for (double alpha : {0.0, 0.7}) {
        double x[3] = {1.0, 2.0, 3.0}, v[3] = {-0.2, 0.3, 1.0}, w[3] = {0.5, -1.0, 0.0}, u0[3], s0[3];
        for (int c = 0; c < 3; c++) {
            u0[c] = v[c] + 0.5 * dt * (F[c] / m + g[c]);  // undamped: the velocity at the first forces
            s0[c] = w[c] + 0.5 * dt * M[c] / I;
        }
        const double K0 = kineticEnergy(m, I, v, w);
        StepPower total, last;
        const int N = 1000;
        double vb[3], wb[3];
        for (int n = 1; n <= N; n++) {
            for (int c = 0; c < 3; c++) {
                vb[c] = v[c];
                wb[c] = w[c];
            }
            last = StepPower();
            leapfrogSphere(x, v, w, nullptr, F, M, F, M, m, I, 0, g, alpha, dt, last);
            total.work += last.work;
            total.dissipated += last.dissipated;
        }
        if (alpha == 0.0) {
            double u[3], s[3];
            for (int c = 0; c < 3; c++) {
                u[c] = u0[c] + (N - 1) * dt * (F[c] / m + g[c]);
                s[c] = s0[c] + (N - 1) * dt * M[c] / I;
            }
            CHECK_CLOSE(last.kinetic, kineticEnergy(m, I, u, s), 1e-12, 0.0);
            CHECK(total.dissipated == 0.0 && last.dissipated_ahead == 0.0);
        } else {
            CHECK(total.dissipated > 0.0);
        }
        CHECK_CLOSE(last.kinetic, kineticEnergyWholeStep(m, I, vb, v, wb, w), 0.0, 0.0);
        double a2 = 0.0, b2 = 0.0;
        for (int c = 0; c < 3; c++) {
            a2 += (v[c] - vb[c]) * (v[c] - vb[c]) / (dt * dt);
            b2 += (w[c] - wb[c]) * (w[c] - wb[c]) / (dt * dt);
        }
        const double work = total.work - last.work_ahead, lost = total.dissipated - last.dissipated_ahead;
        const double shadow = -(m * a2 + I * b2) * dt * dt / 8.0;
        CHECK_CLOSE(work + K0 - last.kinetic - lost, shadow, 1e-6, 1e-12 * std::abs(work));
    }
}

// Orientation: a constant spin w about z turns q by |w| dt per step about z (1e-12 after 1000
// steps), stays a unit quaternion; no spin leaves q untouched.
static void testLeapfrogOrientation() {
    const double m = 1.0, I = 0.4, dt = 1e-3, Z[3] = {0, 0, 0};
    double x[3] = {0, 0, 0}, v[3] = {0, 0, 0}, w[3] = {0, 0, 3.0}, q[4] = {1, 0, 0, 0};
    StepPower p;
    for (int n = 0; n < 1000; n++) leapfrogSphere(x, v, w, q, Z, Z, Z, Z, m, I, 0, Z, 0.0, dt, p);
    const double half = 0.5 * 3.0 * 1000 * dt;
    CHECK_CLOSE(q[0], std::cos(half), 1e-12, 1e-12);
    CHECK_CLOSE(q[3], std::sin(half), 1e-12, 1e-12);
    CHECK(q[1] == 0.0 && q[2] == 0.0);
    double x2[3] = {0, 0, 0}, v2[3] = {1, 0, 0}, w2[3] = {0, 0, 0}, q2[4] = {0.5, 0.5, 0.5, 0.5};
    leapfrogSphere(x2, v2, w2, q2, Z, Z, Z, Z, m, I, 0, Z, 0.0, dt, p);
    CHECK(q2[0] == 0.5 && q2[1] == 0.5 && q2[2] == 0.5 && q2[3] == 0.5);
}

// Kinetic energy of known states (exact in binary): m = 2, v = (1, 2, 3): 14 J; I = 0.5,
// w = (0, 0, 2): 1 J; the array form sums in index order.
static void testKineticEnergy() {
    const double v[6] = {1, 2, 3, 0, 0, -4}, w[6] = {0, 0, 2, 1, 0, 0};
    const double mass[2] = {2.0, 0.25}, inertia[2] = {0.5, 8.0};
    CHECK(kineticEnergy(2.0, 0.5, v, w) == 15.0);
    CHECK(kineticEnergy(0.25, 8.0, v + 3, w + 3) == 2.0 + 4.0);
    CHECK(kineticEnergy(2, mass, inertia, v, w) == 21.0);
    CHECK(kineticEnergy(0, mass, inertia, v, w) == 0.0);
}

// Unbalanced-force ratio, hand-built: interactions 3 N and 5 N (mean 4 N); particle A net
// (3, 4, 0) = force (3, 4, 20) + m g with m = 2, g = (0, 0, -10): |net| 5 N; B blocked in x, y, z:
// not movable; C blocked in z only: its z force does not count, net (0, 0, .) -> 0. Ratio
// (5 + 0) / 2 / 4 = 0.625, exact. No interaction or nothing movable: 0.
static void testUnbalancedForce() {
    const double g[3] = {0, 0, -10.0};
    UnbalancedForce u;
    const double fa[3] = {3, 4, 20}, fb[3] = {100, 100, 100}, fc[3] = {0, 0, 7};
    u.addParticle(fa, 2.0, g, 0);
    u.addParticle(fb, 1.0, g, kBlockedTranslation);
    u.addParticle(fc, 1.0, g, 0x04 | kBlockedRotation);
    CHECK(u.movable == 2.0 && u.residual_sum == 5.0);
    CHECK(u.ratio() == 0.0);
    u.addInteraction(3.0);
    u.addInteraction(5.0);
    CHECK(u.ratio() == 0.625);
    UnbalancedForce none;
    none.addParticle(fb, 1.0, g, kBlockedTranslation);
    none.addInteraction(1.0);
    CHECK(none.ratio() == 0.0);
    UnbalancedForce tiny;  // a zero force scale is floored, not divided by
    tiny.addParticle(fa, 2.0, g, 0);
    tiny.addInteraction(0.0);
    CHECK(std::isfinite(tiny.ratio()) && tiny.ratio() > 0);
    // parts added in: the particles on one, the interactions on another, the same ratio
    UnbalancedForce particles, bonds, loads;
    particles.addParticle(fa, 2.0, g, 0);
    particles.addParticle(fc, 1.0, g, 0x04 | kBlockedRotation);
    bonds.addInteraction(3.0);
    loads.addInteraction(5.0);
    bonds.add(loads);
    particles.add(bonds);
    CHECK(particles.scale_count == 2.0 && particles.scale_sum == 8.0 && particles.ratio() == 0.625);
    // energy balance store loss: 3 J in, store grew from 1 to 2.5 J: 1.5 J lost
    CHECK(EnergyBalance::storeLoss(3.0, 2.5, 1.0) == 1.5);
}

// Unbalanced-load ratio of structures, hand-built with length 0.5 m: particle A free, net force
// (3, 4, 0) N (force (3, 4, 20) + m g, m = 2) and moment (0, 0, 1) N m: 5 + 1 / 0.5 = 7; B clamped
// (all six blocked): not movable; C translations blocked, rotations free, moment (0, 6, 8): 0 + 10 / 0.5
// = 20 (its force does not count). Mean (7 + 20) / 2 = 13.5; scale (3 + 5 + 2 / 0.5) / 2 = 6: ratio
// 2.25, exact in binary. The same sums as tbbm.harness.dynamics.unbalanced_load_ratio (tests/).
static void testUnbalancedLoad() {
    const double g[3] = {0, 0, -10.0}, L = 0.5;
    UnbalancedLoad u;
    const double fa[3] = {3, 4, 20}, ma[3] = {0, 0, 1}, fb[3] = {100, 100, 100}, mc[3] = {0, 6, 8};
    u.addParticle(fa, ma, 2.0, g, 0, L);
    u.addParticle(fb, fb, 1.0, g, kBlockedTranslation | kBlockedRotation, L);
    u.addParticle(fb, mc, 1.0, g, kBlockedTranslation, L);
    CHECK(u.movable == 2.0 && u.residual_sum == 27.0);
    CHECK(u.ratio(L) == 0.0);  // nothing pushes yet
    u.scale_sum = 8.0;
    u.moment_scale_sum = 2.0;
    u.scale_count = 2.0;
    CHECK(u.ratio(L) == 2.25);
    UnbalancedLoad none;  // everything clamped: 0
    none.addParticle(fb, fb, 1.0, g, kBlockedTranslation | kBlockedRotation, L);
    none.scale_count = 1.0;
    none.scale_sum = 1.0;
    CHECK(none.ratio(L) == 0.0);
}

// The batch steps four bonds per vector register and the rest one by one; every bond's record, loads
// and failure are those of calculateForce on it alone, bit for bit: bonds that fail in a lane, hinges,
// broken bonds, a fast spin (libm's twist in one lane), a bond of zero length in a group (the group
// steps one by one) and ranges that cut groups anywhere.
static void testBatchLanesEqualSingle() {
    BondParameters p{40e9, 0.2};
    p.tensile_strength = 3e6;
    p.compressive_strength = 3e7;
    p.shear_strength = 4e6;
    p.cov_tensile = p.cov_compressive = p.cov_shear = 0.8;
    TimoshenkoBeamBond m;
    m.setup(p);
    m.starting();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1, 1);
    const int nb = 200;
    const double r = 1e-3, dt = 1e-7;
    std::vector<BodyState> bodies(nb);
    for (int i = 0; i < nb; ++i)
        for (int c = 0; c < 3; ++c) {
            bodies[i].position[c] = 1.8e-3 * (c == 0 ? i % 10 : c == 1 ? (i / 10) % 10 : i / 100) + 1e-4 * u(rng);
            bodies[i].velocity[c] = 0.01 * u(rng);
            bodies[i].angular_velocity[c] = 1 * u(rng);
        }
    for (int c = 0; c < 3; ++c) bodies[17].angular_velocity[c] = 3e3;  // |tau| > 1e-4: libm's cos and sin
    std::vector<std::int32_t> ea, eb;
    for (int i = 0; i < nb; ++i)
        for (int j = i + 1; j < nb; ++j) {
            double s = 0;
            for (int c = 0; c < 3; ++c) s += std::pow(bodies[j].position[c] - bodies[i].position[c], 2);
            if (s < std::pow(2.2e-3, 2)) {
                ea.push_back(i);
                eb.push_back(j);
            }
        }
    const int n = int(ea.size()), P = TimoshenkoBeamBond::kPropertySize;
    std::vector<double> single(std::size_t(n) * P);
    auto element_of = [&](int i) {
        ElementData e{};
        e.id = i;
        e.radius = r;
        for (int c = 0; c < 3; ++c) {
            e.position[c] = bodies[i].position[c];
            e.velocity[c] = bodies[i].velocity[c];
            e.angular_velocity[c] = bodies[i].angular_velocity[c];
        }
        return e;
    };
    for (int k = 0; k < n; ++k) m.initialiseBond(element_of(ea[k]), element_of(eb[k]), single.data() + std::size_t(k) * P);
    for (int k = 5; k < n; k += 37) releaseBondEnd(single.data() + std::size_t(k) * P, 'a', 2);  // hinges among the lanes
    for (int k = 9; k < n; k += 23) single[std::size_t(k) * P + TimoshenkoBeamBond::kFailure] = ShearFailure;  // broken
    std::vector<double> batch = single;
    std::vector<BondLoads> loads(n);
    BondList list{ea.data(), eb.data(), batch.data(), loads.data()};
    std::size_t failures = 0;
    bool libm_twist = false;
    for (int step = 0; step < 60; ++step) {
        for (int i = 0; i < nb; ++i)
            for (int c = 0; c < 3; ++c) bodies[i].position[c] += bodies[i].velocity[c] * dt;
        for (int k = 0; k < n; ++k)  // bonds of the fast-spinning body stepped intact
            if ((ea[k] == 17 || eb[k] == 17) && single[std::size_t(k) * P + TimoshenkoBeamBond::kFailure] == NotFailed)
                libm_twist = true;
        if (step == 30) bodies[eb[40]] = bodies[ea[40]];  // a zero-length bond: its group steps one by one
        std::vector<std::size_t> failed_single, failed_batch;
        std::vector<BondLoads> single_loads(n);
        for (int k = 0; k < n; ++k) {
            const ContactResult res = m.calculateForce(element_of(ea[k]), element_of(eb[k]), dt, single.data() + std::size_t(k) * P);
            if (res.failed_now) failed_single.push_back(std::size_t(k));
            for (int c = 0; c < 3; ++c) {
                single_loads[k].force_a[c] = res.element1.force[c];
                single_loads[k].torque_a[c] = res.element1.torque[c];
                single_loads[k].torque_b[c] = res.element2.torque[c];
            }
        }
        const std::size_t cut1 = std::size_t(step % 7), cut2 = std::size_t(n / 2 + step % 5);  // groups cut anywhere
        std::size_t nf = m.calculateForces(bodies.data(), list, 0, cut1, dt, &failed_batch);
        nf += m.calculateForces(bodies.data(), list, cut1, cut2, dt, &failed_batch);
        nf += m.calculateForces(bodies.data(), list, cut2, std::size_t(n), dt, &failed_batch);
        CHECK(nf == failed_single.size() && failed_batch == failed_single);
        failures += nf;
        CHECK(std::memcmp(single.data(), batch.data(), single.size() * sizeof(double)) == 0);
        CHECK(std::memcmp(single_loads.data(), loads.data(), loads.size() * sizeof(BondLoads)) == 0);
        if (step == 30) bodies[eb[40]].position[0] += 1.8e-3;
    }
    std::printf("    %d bonds, %zu failed in 60 steps, batch = single bit for bit\n", n, failures);
    CHECK(failures > 5 && failures < std::size_t(n) / 2);
    CHECK(libm_twist);
}

// A host may store its bonds in a spatial order (spatialBondOrder) and sum each body's loads in
// its users' order (BondIncidence's sum_order): every bit equals the unpermuted batch.
static void testSpatialOrder() {
    BondParameters p{40e9, 0.2};
    p.tensile_strength = 2e6;  // some bonds fail, so the failure path is permuted too
    p.cov_tensile = 0.5;
    TimoshenkoBeamBond m;
    m.setup(p);
    m.starting();
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    const int nb = 300;
    const double r = 1e-3, dt = 1e-7;
    std::vector<BodyState> bodies(nb);
    std::vector<double> pos(3 * nb);
    for (int i = 0; i < nb; ++i)
        for (int c = 0; c < 3; ++c) {
            bodies[i].position[c] = pos[3 * i + c] = 0.05 * u(rng) + 0.01 * c;
            bodies[i].velocity[c] = 0.5 * u(rng);
            bodies[i].angular_velocity[c] = 100 * u(rng);
        }
    // each body bonded to its nearest neighbours, the pairs in increasing (i, j) as a host makes them
    std::vector<std::pair<int, int>> pairs;
    for (int i = 0; i < nb; ++i) {
        std::vector<std::pair<double, int>> d;
        for (int j = 0; j < nb; ++j)
            if (j != i) {
                double s = 0;
                for (int c = 0; c < 3; ++c) s += (pos[3 * j + c] - pos[3 * i + c]) * (pos[3 * j + c] - pos[3 * i + c]);
                d.emplace_back(s, j);
            }
        std::sort(d.begin(), d.end());
        for (int q = 0; q < 5; ++q) pairs.emplace_back(std::min(i, d[q].second), std::max(i, d[q].second));
    }
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    const int n = int(pairs.size());
    std::vector<std::int32_t> ea(n), eb(n);
    std::vector<double> props(std::size_t(n) * TimoshenkoBeamBond::kPropertySize);
    for (int k = 0; k < n; ++k) {
        ea[k] = pairs[k].first;
        eb[k] = pairs[k].second;
        ElementData a{}, b{};
        a.id = ea[k];
        b.id = eb[k];
        a.radius = b.radius = r;
        for (int c = 0; c < 3; ++c) {
            a.position[c] = bodies[ea[k]].position[c];
            b.position[c] = bodies[eb[k]].position[c];
        }
        m.initialiseBond(a, b, props.data() + std::size_t(k) * TimoshenkoBeamBond::kPropertySize);
    }
    const std::vector<std::int32_t> order = spatialBondOrder(pos.data(), nb, ea.data(), eb.data(), n);
    std::vector<int> seen(n, 0);
    for (int q = 0; q < n; ++q) ++seen[std::size_t(order[q])];
    CHECK(std::count(seen.begin(), seen.end(), 1) == n);  // a permutation
    // stored position of each bond, and the permuted arrays
    const int P = TimoshenkoBeamBond::kPropertySize;
    std::vector<std::int32_t> slot(n), sa(n), sb(n);
    std::vector<double> sprops(props.size());
    for (int q = 0; q < n; ++q) {
        const int k = order[q];
        slot[k] = q;
        sa[q] = ea[k];
        sb[q] = eb[k];
        std::copy(props.begin() + std::ptrdiff_t(k) * P, props.begin() + std::ptrdiff_t(k + 1) * P, sprops.begin() + std::ptrdiff_t(q) * P);
    }
    // in the spatial order consecutive bonds are near each other (path through the midpoints)
    auto walk = [&](const std::vector<std::int32_t>& a, const std::vector<std::int32_t>& b) {
        double s = 0;
        for (int q = 1; q < n; ++q)
            for (int c = 0; c < 3; ++c)
                s += std::abs(pos[3 * a[q] + c] + pos[3 * b[q] + c] - pos[3 * a[q - 1] + c] - pos[3 * b[q - 1] + c]) / 2;
        return s;
    };
    CHECK(walk(sa, sb) < 0.5 * walk(ea, eb));
    std::vector<BondLoads> l0(n), l1(n);
    BondList L0{ea.data(), eb.data(), props.data(), l0.data()}, L1{sa.data(), sb.data(), sprops.data(), l1.data()};
    BondIncidence i0, i1;
    i0.build(nb, ea.data(), eb.data(), n);
    i1.build(nb, sa.data(), sb.data(), n, slot.data());
    std::vector<double> f0(3 * nb), t0(3 * nb), f1(3 * nb), t1(3 * nb);
    std::size_t failed0 = 0, failed1 = 0;
    for (int step = 0; step < 50; ++step) {
        for (int i = 0; i < nb; ++i)
            for (int c = 0; c < 3; ++c) bodies[i].position[c] += bodies[i].velocity[c] * dt;
        failed0 += m.calculateForces(bodies.data(), L0, 0, n, dt);
        failed1 += m.calculateForces(bodies.data(), L1, 0, 317, dt) + m.calculateForces(bodies.data(), L1, 317, n, dt);
        i0.sumLoads(l0.data(), 0, nb, f0.data(), t0.data());
        i1.sumLoads(l1.data(), 0, nb, f1.data(), t1.data());
        CHECK(std::memcmp(f0.data(), f1.data(), f0.size() * sizeof(double)) == 0);
        CHECK(std::memcmp(t0.data(), t1.data(), t0.size() * sizeof(double)) == 0);
    }
    CHECK(failed0 == failed1 && failed0 > 0 && failed0 < std::size_t(n));
    for (int k = 0; k < n; ++k)
        CHECK(std::memcmp(props.data() + std::size_t(k) * P, sprops.data() + std::size_t(slot[k]) * P, P * sizeof(double)) == 0);
    for (int k = 0; k < n; k += 7) CHECK(i1.find(eb[k], ea[k], sa.data(), sb.data()) == slot[k]);
}

// Follower loads on a regular N-gon and on a closed and an open surface: the resultants are exact in
// closed form (1e-12 relative: a few operations per node, ~1e-15 rounding).
static void testFollowerLoads() {
    const int N = 12;
    const double R = 0.7, q = 3.0, axis[3] = {0, 0, 1};
    std::vector<double> x(3 * N), f(3 * N, 0.0);
    std::vector<std::int32_t> seg;
    for (int k = 0; k < N; ++k) {
        const double a = 2 * M_PI * k / N;
        x[3 * k] = R * std::cos(a);
        x[3 * k + 1] = R * std::sin(a);
        x[3 * k + 2] = 0.25;
        seg.push_back(k);
        seg.push_back((k + 1) % N);
    }
    addFollowerLineLoad(x.data(), seg.data(), std::size_t(N), q, axis, f.data());
    // anticlockwise ring: each node pushed inwards by q l cos(pi/N) = q R sin(2 pi/N)
    const double inward = q * R * std::sin(2 * M_PI / N);
    double sum[3] = {0, 0, 0};
    for (int k = 0; k < N; ++k) {
        const double a = 2 * M_PI * k / N;
        CHECK_CLOSE(f[3 * k], -inward * std::cos(a), 1e-12, 1e-14);
        CHECK_CLOSE(f[3 * k + 1], -inward * std::sin(a), 1e-12, 1e-14);
        CHECK(f[3 * k + 2] == 0.0);
        for (int c = 0; c < 3; ++c) sum[c] += f[3 * k + c];
    }
    for (int c = 0; c < 3; ++c) CHECK(std::abs(sum[c]) < 1e-13);
    // a unit square in z = 0 as two right-handed triangles: p A along +z, a third per triangle node
    const double sq[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const std::int32_t tri[6] = {0, 1, 2, 0, 2, 3};
    double g[12] = {0};
    addFollowerPressure(sq, tri, 2, 6.0, g);
    CHECK_CLOSE(g[2], 2.0, 1e-12, 0.0);   // node 0 in both triangles: 2 x p (1/2) / 3
    CHECK_CLOSE(g[5], 1.0, 1e-12, 0.0);
    CHECK_CLOSE(g[8], 2.0, 1e-12, 0.0);
    CHECK_CLOSE(g[11], 1.0, 1e-12, 0.0);
    CHECK(g[0] == 0.0 && g[1] == 0.0);
    // a closed, outward-oriented tetrahedron: zero resultant under any pressure
    const double te[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const std::int32_t faces[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    double h[12] = {0};
    addFollowerPressure(te, faces, 4, 5.0, h);
    for (int c = 0; c < 3; ++c) CHECK(std::abs(h[c] + h[3 + c] + h[6 + c] + h[9 + c]) < 1e-14);
    CHECK(rampFactor(0.5, 2.0) == 0.25 && rampFactor(3.0, 2.0) == 1.0 && rampFactor(-1.0, 2.0) == 0.0);
    CHECK(rampFactor(0.0, 0.0) == 1.0);
}

int main() {
    struct Case {
        const char* name;
        void (*fn)();
    };
    const Case cases[] = {
        {"stiffness matrix: eqs 3-14, symmetric, six rigid modes", testStiffnessMatrix},
        {"equilibrium: end forces and moments balance", testEquilibrium},
        {"released end moments: condensed eq 3, propped cantilever 3EI/L^3 (1 + Phi/4)^-1", testReleasedEndMoments},
        {"axial tension/compression F = EA/L0 dL", testAxial},
        {"twist M = GJ/L0 dtheta", testTwist},
        {"cantilever and simply supported beam (28.7169 mm)", testBeamClosedForms},
        {"rigid rotation in 28 directions leaves F ~ 0", testRigidRotation},
        {"frame continuity: carried vs paper through +Z", testFrameContinuity},
        {"failure criteria and mode selection (eqs 26-30)", testFailure},
        {"reproducible strengths (eqs 32-34, splitmix64)", testStrengths},
        {"truncated strengths (eq 34 read as a truncated normal)", testTruncatedStrengths},
        {"unbreakable bonds skip the stresses; bondStresses on demand", testUnbreakableSkipsStresses},
        {"the failure screen misses no failure near the failure surface", testFailureScreenMissesNoFailure},
        {"critical time steps (eqs 38-40, Gershgorin)", testTimeSteps},
        {"parameter errors name their key", testParameterErrors},
        {"energy U(F) = 1/2 u^T K u", testEnergy},
        {"host pair order does not matter", testPairOrder},
        {"spatial storage order of a batch: same bits", testSpatialOrder},
        {"batch in vector lanes = single calls, bit for bit", testBatchLanesEqualSingle},
        {"Hertz-Mindlin no-slip contact", testHertzMindlin},
        {"Hertz-Mindlin: rigid turns carry the springs, relative rolling comes to rest", testHertzMindlinRollingAndTurning},
        {"Hertz-Mindlin of two materials: Hertz's closed form, symmetric, one material bit for bit", testHertzMindlinTwoMaterials},
        {"particle-platen contact (Hertz on a plane, incremental tangential force)", testPlaneContact},
        {"property table and life cycle", testPropertiesAndLifeCycle},
        {"harness: leap-frog free sphere under constant load (parabola, work = dK)", testLeapfrogFreeSphere},
        {"harness: non-viscous damping, gravity undamped, blocked DOFs, balance", testLeapfrogDamping},
        {"harness: energy columns at the instant of the forces (whole-step kinetic, work up to it)", testLeapfrogWholeStepEnergy},
        {"harness: orientation quaternion under constant spin", testLeapfrogOrientation},
        {"harness: kinetic energy of known states", testKineticEnergy},
        {"harness: unbalanced-force ratio, hand-built", testUnbalancedForce},
        {"harness: unbalanced-load ratio of structures (moments over a length), hand-built", testUnbalancedLoad},
        {"follower line load on a ring, pressure on surfaces, ramp", testFollowerLoads},
    };
    int passed = 0, failed = 0;
    for (const Case& c : cases) {
        const int before = g_fail;
        try {
            c.fn();
        } catch (const std::exception& e) {
            ++g_fail;
            std::printf("    FAIL: unexpected exception: %s\n", e.what());
        }
        const bool ok = g_fail == before;
        (ok ? passed : failed)++;
        std::printf("[%s] %s\n", ok ? "PASS" : "FAIL", c.name);
    }
    std::printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
