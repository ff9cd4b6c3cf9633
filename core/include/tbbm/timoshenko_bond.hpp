// Timoshenko Beam Bond Model (Brown, Chen & Ooi 2014), host-independent core.
// The algorithm is docs/bond-algorithm.md, followed step by step; the interface mirrors EDEM's
// IPluginContactModel: setup / starting / calculateForce / stopping, per-contact properties
// declared by the model and stored by the host as one flat double array per bond.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <limits>
#include <vector>

#include "tbbm/common.hpp"
#include "tbbm/strengths.hpp"

namespace tbbm {

enum class FrameRule {
    Carried,  // frame transported with the bond, twisted by the mean spin (default, continuous)
    Paper,    // rebuilt from the axis every step (eqs 21-23); jumps when the axis passes +-Z
};

// Failure modes as stored in the "failure" property.
enum FailureMode : int { NotFailed = 0, TensileFailure = 1, CompressiveFailure = 2, ShearFailure = 3 };

struct BondParameters {
    double young;                          // Pa, bond material modulus E
    double poisson;                        // -, bond material Poisson ratio nu
    double shear_form_factor = 10.0 / 9.0; // -, f_s (10/9 for a circle)
    double radius = 0;                     // m, absolute bond radius; 0 => radius_multiplier * min(r)
    double radius_multiplier = 1;          // -, lambda of eq 31
    double contact_radius_multiplier = 1;  // -, eta of eqs 1-2 (bonding range)
    double tensile_strength = INFINITY, compressive_strength = INFINITY, shear_strength = INFINITY;  // Pa
    double cov_compressive = 0, cov_tensile = 0, cov_shear = 0;  // -, coefficients of variation
    std::uint64_t seed = 1;
    FrameRule frame_rule = FrameRule::Carried;
    StrengthLimit strength_limit = StrengthLimit::Truncate;  // reading of eq 34 (strengths.hpp)
};

// Section and stiffness terms of one bond (eqs 3-14): the only place these formulas are written.
struct BondSection {
    double r, A, I, J, G, Phi, k;
    double K1, K2, K3, K4, K5, K6;
};
BondSection bondSection(double young, double poisson, double shear_form_factor, double bond_radius,
                        double length0) noexcept;

// Initial frame from the axis (eqs 21-23): rows e1, e2, e3 of Q.
void initialFrame(const Vec3& e1, double Q[9]) noexcept;

struct BondEnergy {
    double axial = 0;    // J, F_bx^2 / (2 K1)
    double twist = 0;    // J, M_bx^2 / (2 K4)
    double bending = 0;  // J, both bending planes (bending and shear)
    double total = 0;    // J
};

// Elastic energy as a function of the local end forces alone (bond-algorithm.md step 7).
BondEnergy bondEnergy(const double F[12], const double K[6]) noexcept;

// Released end moments (hinges): bits of the "release" property, one per (end, local bending axis).
enum ReleaseBits : int { ReleaseAE2 = 1, ReleaseAE3 = 2, ReleaseBE2 = 4, ReleaseBE3 = 8 };

// Releases the bending moment of an initialised bond at one end about one of its local bending axes (a
// hinge: the bending-plane block of eq 3 condensed for that end rotation, docs/bond-algorithm.md "Released
// end moments"). From then on the bond carries no moment there and that end turns freely about the axis,
// which turns with the bond. end: 'a' (the smaller id) or 'b'; axis: 2 or 3 (local e2 or e3). Releasing
// the same end and axis again changes nothing. Throws ParameterError naming the argument ("end", "axis")
// for another value, and std::invalid_argument for a block that is no intact bond or that already carries
// a moment at that end about that axis (release before the bond is loaded).
void releaseBondEnd(double* props, char end, int axis);

// The local bending axis (2: e2, 3: e3) of a bond's frame along the global direction `axis` (either sense,
// within 1e-9 of parallel); throws ParameterError("axis", ...) for a direction along neither.
int bondBendingAxis(const double* props, const Vec3& axis);

// Bond stresses of eqs 26-30 from a bond's properties (its local end forces and section).
struct BondStresses {
    double tensile = 0;      // sigma_T, Pa
    double compressive = 0;  // sigma_C, Pa
    double shear = 0;        // tau, Pa
};
BondStresses bondStresses(const double* props) noexcept;

struct ContactResult {
    ElementForces element1;  // on the first element as passed by the host
    ElementForces element2;  // on the second element as passed by the host
    BondEnergy energy;
    // Stresses of this step, evaluated only when the model checks breakage (some finite mean
    // strength); otherwise NaN, and bondStresses(props) gives them on demand.
    double sigma_tensile = std::numeric_limits<double>::quiet_NaN();      // Pa
    double sigma_compressive = std::numeric_limits<double>::quiet_NaN();  // Pa
    double tau_shear = std::numeric_limits<double>::quiet_NaN();          // Pa
    int failure = NotFailed;       // FailureMode of the bond after this call
    bool failed_now = false;       // the bond broke in this call
    bool intact = false;           // an initialised, unbroken bond applied its force
};

// ---------------------------------------------------------------- batch interface
// One body as a batch reads it: position at step n, velocities at n-1/2, packed so that a bond
// end is one contiguous 72-byte read. Hosts gather these once per step, by their dense index.
struct BodyState {
    double position[3];          // m
    double velocity[3];          // m/s
    double angular_velocity[3];  // rad/s
};

// Global loads of one bond on its two bodies, end a being the smaller id; the force on end b is
// -force_a (equal and opposite, eq 3), so it is not stored.
struct BondLoads {
    double force_a[3];   // N, on body a
    double torque_a[3];  // N m, on body a
    double torque_b[3];  // N m, on body b
};

// A host's flat bond list: bond k joins bodies end_a[k] (the smaller id) and end_b[k] (dense
// indices into the BodyState array); its state is props[k * kPropertySize ...].
struct BondList {
    const std::int32_t* end_a = nullptr;
    const std::int32_t* end_b = nullptr;
    double* props = nullptr;
    BondLoads* loads = nullptr;  // out: one per bond (zero for a bond that is broken or fails now)
};

// Which bond ends each body carries, in a fixed order: the order in which a body's bond loads are
// summed, so that the sum does not depend on how the bonds were split over threads or ranks. By
// default that is increasing bond index; a host that stores its bonds in another order than its
// users number them (spatialBondOrder) passes sum_order, the stored positions in the users'
// order (sum_order[q] = where bond q is stored), so the sums keep the users' order, bit for bit.
class BondIncidence {
public:
    void build(std::size_t n_bodies, const std::int32_t* end_a, const std::int32_t* end_b, std::size_t n_bonds,
               const std::int32_t* sum_order = nullptr);
    std::size_t bodies() const noexcept { return start_.empty() ? 0 : start_.size() - 1; }
    std::size_t degree(std::size_t body) const noexcept { return std::size_t(start_[body + 1] - start_[body]); }
    // Force and torque of the bonds on bodies [first, last), 3 + 3 per body, written (not added).
    void sumLoads(const BondLoads* loads, std::size_t first, std::size_t last, double* force, double* torque) const noexcept;
    // Index (stored position) of the bond joining bodies a and b (either order), -1 if none.
    long find(std::int32_t a, std::int32_t b, const std::int32_t* end_a, const std::int32_t* end_b) const noexcept;
    std::size_t bytes() const noexcept { return start_.size() * sizeof(std::int64_t) + entry_.size() * sizeof(std::int32_t); }

private:
    std::vector<std::int64_t> start_;  // n_bodies + 1
    std::vector<std::int32_t> entry_;  // 2 bond + side (0: end a, 1: end b)
};

// A storage order of bonds for locality: bodies ranked along a Morton (Z-order) curve of their
// positions (3 per body, e.g. at bonding; ties by index), bonds sorted by the rank of their
// lower-ranked body, then of the other (ties by index). Returns order[p] = the bond to store at p.
// The kernel then reads bodies that are near in space one after the other and a body's bonds lie
// close together in the load array; nothing in a bond's arithmetic depends on where it is stored.
std::vector<std::int32_t> spatialBondOrder(const double* positions, std::size_t n_bodies, const std::int32_t* end_a,
                                           const std::int32_t* end_b, std::size_t n_bonds);

class TimoshenkoBeamBond {
public:
    // Fixed property layout (offsets into the host's per-bond array). What a step of an
    // unbreakable bond reads and writes (frame, forces, L0, K, failure) comes first: 29 doubles,
    // four cache lines; of the rest, a step reads only "release" (0 for a bond without hinges).
    static constexpr int kFrame = 0;        // 9: rows e1, e2, e3 of Q (also the frame before the next step)
    static constexpr int kForceLocal = 9;   // 12: F_a M_a F_b M_b, local, on the bond ends
    static constexpr int kLength0 = 21;     // 1
    static constexpr int kStiffness = 22;   // 6: K1..K6
    static constexpr int kFailure = 28;     // 1: FailureMode
    static constexpr int kSection = 29;     // 4: r, A, I, J
    static constexpr int kStrength = 33;    // 3: tensile, compressive, shear
    static constexpr int kOverlap0 = 36;    // 1
    static constexpr int kStress = 37;      // 3: sigma_T, sigma_C, tau that broke the bond (0 while intact)
    static constexpr int kRelease = 40;     // 1: ReleaseBits of the released end moments (0: none)
    static constexpr int kReleaseStiffness = 41;  // 1: Kr = 12 E I / (L0^3 (4 + Phi)) of a released plane, N/m
    static constexpr int kPropertySize = 42;

    // Validates and stores the parameters (throws ParameterError); not allowed while running.
    void setup(const BondParameters& parameters);
    // Start of a run (throws std::logic_error without setup).
    void starting();
    // End of a run; safe to call twice.
    void stopping() noexcept;

    bool isSetUp() const noexcept { return set_up_; }
    bool isRunning() const noexcept { return running_; }
    // Some mean strength is finite: calculateForce evaluates stresses and checks failure.
    bool checksBreakage() const noexcept { return breakable_; }
    const BondParameters& parameters() const noexcept { return p_; }

    static const std::vector<PropertyDeclaration>& contactProperties();
    static int propertySize() noexcept { return kPropertySize; }
    static int offset(const std::string& name);  // throws std::out_of_range on an unknown name

    // |x_b - x_a| <= eta (r_a + r_b) (eqs 1-2).
    bool withinBondingRange(const ElementData& a, const ElementData& b) const noexcept;

    // Creation (section 1): fills props (propertySize() doubles); ids may come in either order.
    // Throws std::invalid_argument for equal ids, L0 <= 0 or bad radii.
    void initialiseBond(const ElementData& a, const ElementData& b, double* props) const;

    // One step of one bond (section 2): positions at step n, velocities at n-1/2, whose increments
    // v dt are read in the mean of the stored frame (step n-1) and the new one (step n), so a rigid
    // rotation adds no axial force. Mutates only props; thread-safe for distinct props.
    ContactResult calculateForce(const ElementData& a, const ElementData& b, double dt, double* props) const noexcept;

    // One step of bonds [begin, end) of a flat list (section 2, the same arithmetic as
    // calculateForce): writes list.loads[k] and mutates list.props of those bonds only, so
    // disjoint ranges may run concurrently. No energy (bondEnergy gives it from the forces on
    // demand). Returns the number of bonds that failed in this call and appends their indices,
    // in increasing order, to *failed when given.
    std::size_t calculateForces(const BodyState* bodies, const BondList& list, std::size_t begin, std::size_t end,
                                double dt, std::vector<std::size_t>* failed = nullptr) const;

private:
    BondParameters p_{1.0, 0.0};
    bool set_up_ = false;
    bool running_ = false;
    bool breakable_ = false;
};

}  // namespace tbbm
