// Command-line driver of one Timoshenko beam bond, for comparison with the NumPy reference.
// stdin, one command per line (blank lines and lines starting with '#' are ignored):
//   params E nu fs radius lambda eta ST SC SS covC covT covS seed frame_rule(carried|paper) [clip|truncate]
//   bond ida idb xa(3) xb(3) ra rb      -> prints "bond L0 K1..K6 ST SC SS"
//   release end(a|b) axis(2|3)          -> the bond's moment at that end about local e2/e3 released (a hinge)
//   step dt xa(3) xb(3) va(3) vb(3) wa(3) wb(3)
//                                       -> prints "result fa(3) ma(3) fb(3) mb(3) energy failure F_local(12)"
// Elements are in the order of the bond line; F_local is in canonical order (a = smaller id).
// The Hertz-Mindlin contact of a pair without a bond (one contact, its properties kept between steps):
//   contact_params density E nu mu mu_r e
//   contact_step dt ida idb xa(3) xb(3) va(3) vb(3) wa(3) wb(3) ra rb ma mb
//                                       -> prints "contact fa(3) ma(3) fb(3) mb(3) props(7)", loads with
//                                          their dissipative parts, props in the core's layout
// Exit 2 with "error: <message>" on stderr for a bad parameter or bond; exit 1 for malformed input.
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "tbbm/hertz_mindlin.hpp"
#include "tbbm/timoshenko_bond.hpp"

namespace {

struct SyntaxError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

double number(const std::string& t) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(t.c_str(), &end);
    if (end == t.c_str() || *end != '\0') throw SyntaxError("not a number: '" + t + "'");
    return v;
}

long integer(const std::string& t) {
    char* end = nullptr;
    const long v = std::strtol(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0') throw SyntaxError("not an integer id: '" + t + "'");
    return v;
}

void print(double v) { std::printf(" %.17g", v); }

}  // namespace

int main() {
    tbbm::TimoshenkoBeamBond model;
    std::vector<double> props(tbbm::TimoshenkoBeamBond::propertySize(), 0.0);
    tbbm::ElementData ea, eb;
    bool have_bond = false;
    tbbm::HertzMindlinContact contact;
    std::vector<double> contact_props(tbbm::HertzMindlinContact::propertySize(), 0.0);
    std::string line;
    long lineno = 0;
    try {
        while (std::getline(std::cin, line)) {
            ++lineno;
            std::istringstream in(line);
            std::vector<std::string> tok;
            for (std::string t; in >> t;) tok.push_back(t);
            if (tok.empty() || tok[0][0] == '#') continue;
            const std::string& cmd = tok[0];
            auto need = [&](std::size_t n) {
                if (tok.size() != n + 1)
                    throw SyntaxError("line " + std::to_string(lineno) + ": '" + cmd + "' takes " + std::to_string(n) +
                                      " values, got " + std::to_string(tok.size() - 1));
            };
            auto vec = [&](std::size_t i) { return tbbm::Vec3{number(tok[i]), number(tok[i + 1]), number(tok[i + 2])}; };
            if (cmd == "params") {
                if (tok.size() != 16) need(14);  // optional 15th value: strength limit (clip|truncate)
                tbbm::BondParameters p{number(tok[1]), number(tok[2])};
                p.shear_form_factor = number(tok[3]);
                p.radius = number(tok[4]);
                p.radius_multiplier = number(tok[5]);
                p.contact_radius_multiplier = number(tok[6]);
                p.tensile_strength = number(tok[7]);
                p.compressive_strength = number(tok[8]);
                p.shear_strength = number(tok[9]);
                p.cov_compressive = number(tok[10]);
                p.cov_tensile = number(tok[11]);
                p.cov_shear = number(tok[12]);
                char* end = nullptr;
                p.seed = std::strtoull(tok[13].c_str(), &end, 10);
                if (end == tok[13].c_str() || *end != '\0') throw SyntaxError("seed is not an unsigned integer: " + tok[13]);
                if (tok[14] == "carried")
                    p.frame_rule = tbbm::FrameRule::Carried;
                else if (tok[14] == "paper")
                    p.frame_rule = tbbm::FrameRule::Paper;
                else
                    throw tbbm::ParameterError("bond.frame_rule", tok[14], "must be carried or paper");
                if (tok.size() == 16) {
                    if (tok[15] == "clip")
                        p.strength_limit = tbbm::StrengthLimit::Clip;
                    else if (tok[15] == "truncate")
                        p.strength_limit = tbbm::StrengthLimit::Truncate;
                    else
                        throw tbbm::ParameterError("bond.strength_limit", tok[15], "must be clip or truncate");
                }
                model.stopping();
                model.setup(p);
                model.starting();
            } else if (cmd == "bond") {
                need(10);
                if (!model.isSetUp()) throw SyntaxError("line " + std::to_string(lineno) + ": 'bond' before 'params'");
                ea = tbbm::ElementData{};
                eb = tbbm::ElementData{};
                ea.id = integer(tok[1]);
                eb.id = integer(tok[2]);
                ea.position = vec(3);
                eb.position = vec(6);
                ea.radius = number(tok[9]);
                eb.radius = number(tok[10]);
                model.initialiseBond(ea, eb, props.data());
                const double* K = props.data() + tbbm::TimoshenkoBeamBond::kStiffness;
                const double* S = props.data() + tbbm::TimoshenkoBeamBond::kStrength;
                std::printf("bond");
                print(props[tbbm::TimoshenkoBeamBond::kLength0]);
                for (int i = 0; i < 6; ++i) print(K[i]);
                for (int i = 0; i < 3; ++i) print(S[i]);
                std::printf("\n");
                have_bond = true;
            } else if (cmd == "release") {
                need(2);
                if (!have_bond) throw SyntaxError("line " + std::to_string(lineno) + ": 'release' before 'bond'");
                if (tok[1].size() != 1) throw tbbm::ParameterError("end", tok[1], "must be 'a' or 'b'");
                tbbm::releaseBondEnd(props.data(), tok[1][0], static_cast<int>(integer(tok[2])));
            } else if (cmd == "step") {
                need(19);
                if (!have_bond) throw SyntaxError("line " + std::to_string(lineno) + ": 'step' before 'bond'");
                const double dt = number(tok[1]);
                ea.position = vec(2);
                eb.position = vec(5);
                ea.velocity = vec(8);
                eb.velocity = vec(11);
                ea.angular_velocity = vec(14);
                eb.angular_velocity = vec(17);
                const tbbm::ContactResult r = model.calculateForce(ea, eb, dt, props.data());
                std::printf("result");
                for (const tbbm::Vec3* v : {&r.element1.force, &r.element1.torque, &r.element2.force, &r.element2.torque})
                    for (double x : *v) print(x);
                print(r.energy.total);
                std::printf(" %d", r.failure);
                for (int i = 0; i < 12; ++i) print(props[tbbm::TimoshenkoBeamBond::kForceLocal + i]);
                std::printf("\n");
            } else if (cmd == "contact_params") {
                need(6);
                contact.stopping();
                contact.setup(tbbm::ContactMaterial{number(tok[1]), number(tok[2]), number(tok[3]), number(tok[4]),
                                                    number(tok[5]), number(tok[6])});
                contact.starting();
                std::fill(contact_props.begin(), contact_props.end(), 0.0);
            } else if (cmd == "contact_step") {
                need(25);
                if (!contact.isSetUp()) throw SyntaxError("line " + std::to_string(lineno) + ": 'contact_step' before 'contact_params'");
                tbbm::ElementData a, b;
                a.id = integer(tok[2]);
                b.id = integer(tok[3]);
                a.position = vec(4);
                b.position = vec(7);
                a.velocity = vec(10);
                b.velocity = vec(13);
                a.angular_velocity = vec(16);
                b.angular_velocity = vec(19);
                a.radius = number(tok[22]);
                b.radius = number(tok[23]);
                a.mass = number(tok[24]);
                b.mass = number(tok[25]);
                const tbbm::HertzMindlinResult r = contact.calculateForce(a, b, number(tok[1]), contact_props.data());
                std::printf("contact");
                for (const tbbm::ElementForces* e : {&r.element1, &r.element2}) {
                    for (int c = 0; c < 3; ++c) print(e->force[c] + e->dissipative_force[c]);
                    for (int c = 0; c < 3; ++c) print(e->torque[c] + e->dissipative_torque[c]);
                }
                for (double x : contact_props) print(x);
                std::printf("\n");
            } else {
                throw SyntaxError("line " + std::to_string(lineno) + ": unknown command '" + cmd + "'");
            }
        }
    } catch (const SyntaxError& e) {
        std::fflush(stdout);
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    } catch (const std::invalid_argument& e) {  // ParameterError and invalid bond inputs
        std::fflush(stdout);
        std::fprintf(stderr, "error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fflush(stdout);
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
    model.stopping();
    contact.stopping();
    return 0;
}
