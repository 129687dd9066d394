// pinocchio, C++ API. Build options (native/CMakeLists.txt):
//   NATIVE_BASE_SPHERICAL = 1: base = JointModelTranslation + JointModelSphericalZYX (same
//       coordinates, fewer joints; rounding differs from the twin's chain)
//   NATIVE_SMALL_COLLECTION = 1: the templates are instantiated for a joint collection of only
//       the joints used here instead of pinocchio's 25 (same numbers, much shorter compile)
#include "core/dynamics.hpp"

#include <cmath>
#include <vector>

#ifdef _WIN32
// A DLL exports what is marked __declspec(dllexport). The header-only parts of
// boost.serialization that pinocchio includes mark a few of their symbols so on Windows (for
// boost's own DLL); unmarked here, the FMU DLL exports the FMI functions only (the version script
// does the same for the Linux .so).
#include <boost/config.hpp>
#undef BOOST_SYMBOL_EXPORT
#define BOOST_SYMBOL_EXPORT
#include <boost/serialization/force_include.hpp>
#undef BOOST_DLLEXPORT
#define BOOST_DLLEXPORT
#endif

// pinocchio asks boost::get for joint types (mimic) that a small collection does not hold; the
// relaxed get answers "not this type" instead of refusing to compile.
#define BOOST_VARIANT_USE_RELAXED_GET_BY_DEFAULT
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/math.hpp>

#ifndef NATIVE_BASE_SPHERICAL
#define NATIVE_BASE_SPHERICAL 0
#endif
#ifndef NATIVE_SMALL_COLLECTION
#define NATIVE_SMALL_COLLECTION 1
#endif

namespace core {

#if NATIVE_SMALL_COLLECTION
// Only the joints a robot table can name (RX..PZ, RevoluteUnaligned, PrismaticUnaligned) and the
// spherical base's; everything else in pinocchio's default collection (free-flyer, planar,
// composite, mimic, helical, ...) is left out of the boost::variant, so the algorithms' visitors
// are instantiated for 10 joint types instead of 25.
template <typename _Scalar, int _Options>
struct SpaceRobotJointCollectionTpl {
    typedef _Scalar Scalar;
    static constexpr int Options = _Options;
    typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
    typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
    typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
    typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 0> JointModelPX;
    typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 1> JointModelPY;
    typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 2> JointModelPZ;
    typedef pinocchio::JointModelTranslationTpl<Scalar, Options> JointModelTranslation;
    typedef pinocchio::JointModelSphericalZYXTpl<Scalar, Options> JointModelSphericalZYX;
    typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
    typedef pinocchio::JointModelPrismaticUnalignedTpl<Scalar, Options> JointModelPrismaticUnaligned;
    typedef boost::variant<JointModelRX, JointModelRY, JointModelRZ, JointModelPX, JointModelPY,
                           JointModelPZ, JointModelTranslation, JointModelSphericalZYX,
                           JointModelRevoluteUnaligned, JointModelPrismaticUnaligned>
        JointModelVariant;
    typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
    typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
    typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
    typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 0> JointDataPX;
    typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 1> JointDataPY;
    typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 2> JointDataPZ;
    typedef pinocchio::JointDataTranslationTpl<Scalar, Options> JointDataTranslation;
    typedef pinocchio::JointDataSphericalZYXTpl<Scalar, Options> JointDataSphericalZYX;
    typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
    typedef pinocchio::JointDataPrismaticUnalignedTpl<Scalar, Options> JointDataPrismaticUnaligned;
    typedef boost::variant<JointDataRX, JointDataRY, JointDataRZ, JointDataPX, JointDataPY,
                           JointDataPZ, JointDataTranslation, JointDataSphericalZYX,
                           JointDataRevoluteUnaligned, JointDataPrismaticUnaligned>
        JointDataVariant;
};
typedef pinocchio::ModelTpl<double, 0, SpaceRobotJointCollectionTpl> Model;
#define NATIVE_COLLECTION_NAME "10 joint types"
#else
typedef pinocchio::Model Model;
#define NATIVE_COLLECTION_NAME "pinocchio's default joint collection"
#endif
typedef Model::Data Data;
typedef Model::JointModel JointModel;
typedef Model::SE3 SE3;
typedef Model::Inertia Inertia;
typedef Model::Frame Frame;
typedef Eigen::VectorXd Vector;

namespace {
constexpr int kBase = 6;

// Constant part Tz(d) Tx(l) Rx(alpha) of a DH transform (robot_table._dh, dynamics._dh_placement).
SE3 dh_placement(const Link& link) {
    const double ca = std::cos(link.alpha), sa = std::sin(link.alpha);
    Eigen::Matrix3d rot;
    rot << 1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca;
    return SE3(rot, Eigen::Vector3d(link.l, 0.0, link.d));
}

Eigen::Matrix3d inertia_matrix(const RigidBody& b) {
    Eigen::Matrix3d m;
    m << b.inertia[0], b.products[0], b.products[1],
         b.products[0], b.inertia[1], b.products[2],
         b.products[1], b.products[2], b.inertia[2];
    return m;
}

// robot_table._mount, _placement
SE3 mount_placement(const RobotDescription& desc, int m) {
    const MountSpec& spec = desc.table.mounts[m];
    Eigen::Matrix3d rot;
    rot << spec.rotation[0], spec.rotation[1], spec.rotation[2], spec.rotation[3], spec.rotation[4],
        spec.rotation[5], spec.rotation[6], spec.rotation[7], spec.rotation[8];
    return SE3(rot, Eigen::Vector3d(desc.mounts[m][0], desc.mounts[m][1], desc.mounts[m][2]));
}

SE3 placement_of(const RobotDescription& desc, const Placement& p) {
    switch (p.kind) {
    case Placement::DH:
        return dh_placement(desc.link(p.dh));
    case Placement::Fixed: {
        Eigen::Matrix4d h;
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) h(r, c) = p.h[4 * r + c];
        const SE3 fixed(h);
        return p.mount < 0 ? fixed : mount_placement(desc, p.mount) * fixed;
    }
    case Placement::Mount:
    default:
        return mount_placement(desc, p.mount);
    }
}

JointModel joint_model(const JointSpec& j) {
    typedef typename Model::JointCollection JC;
    if (j.axis < 0) {
        const Eigen::Vector3d axis(j.axis_vector[0], j.axis_vector[1], j.axis_vector[2]);
        if (j.prismatic) return JointModel(typename JC::JointModelPrismaticUnaligned(axis));
        return JointModel(typename JC::JointModelRevoluteUnaligned(axis));
    }
    if (j.prismatic) {
        if (j.axis == 0) return JointModel(typename JC::JointModelPX());
        if (j.axis == 1) return JointModel(typename JC::JointModelPY());
        return JointModel(typename JC::JointModelPZ());
    }
    if (j.axis == 0) return JointModel(typename JC::JointModelRX());
    if (j.axis == 1) return JointModel(typename JC::JointModelRY());
    return JointModel(typename JC::JointModelRZ());
}
}  // namespace

struct Dynamics::Impl {
    Model model;
    Data data;
    std::vector<pinocchio::FrameIndex> ee;
    std::vector<int> perm;  // paper <-> chain, its own inverse
    Vector q, v, w;         // chain-order scratch

    // robot_table.model_from_table, operation by operation
    explicit Impl(const RobotDescription& desc) {
        model.gravity.setZero();
        pinocchio::JointIndex parent = 0;
#if NATIVE_BASE_SPHERICAL
        parent = model.addJoint(parent, JointModel(typename Model::JointCollection::JointModelTranslation()),
                                SE3::Identity(), "base_xyz");
        parent = model.addJoint(parent, JointModel(typename Model::JointCollection::JointModelSphericalZYX()),
                                SE3::Identity(), "base_zyx");
#else
        typedef typename Model::JointCollection JC;
        parent = model.addJoint(parent, JointModel(typename JC::JointModelPX()), SE3::Identity(), "base_x");
        parent = model.addJoint(parent, JointModel(typename JC::JointModelPY()), SE3::Identity(), "base_y");
        parent = model.addJoint(parent, JointModel(typename JC::JointModelPZ()), SE3::Identity(), "base_z");
        parent = model.addJoint(parent, JointModel(typename JC::JointModelRZ()), SE3::Identity(), "base_yaw");
        parent = model.addJoint(parent, JointModel(typename JC::JointModelRY()), SE3::Identity(), "base_pitch");
        parent = model.addJoint(parent, JointModel(typename JC::JointModelRX()), SE3::Identity(), "base_roll");
#endif
        const pinocchio::JointIndex base = parent;
        model.appendBodyToJoint(base, Inertia(desc.base.mass, Eigen::Vector3d::Zero(), inertia_matrix(desc.base)),
                                SE3::Identity());
        std::vector<pinocchio::JointIndex> ids;
        for (int i = 0; i < desc.n_joints(); ++i) {
            const JointSpec& j = desc.table.joints[i];
            const Link& link = desc.links[i];
            const pinocchio::JointIndex id =
                model.addJoint(j.parent < 0 ? base : ids[j.parent], joint_model(j),
                               placement_of(desc, j.placement), j.name);
            Inertia inertia(link.body.mass, Eigen::Vector3d(link.com[0], link.com[1], link.com[2]),
                            inertia_matrix(link.body));
            if (j.body_in_dh) inertia = dh_placement(link).act(inertia);
            model.appendBodyToJoint(id, inertia, SE3::Identity());
            ids.push_back(id);
        }
        for (const FrameSpec& f : desc.table.end_effectors)
            ee.push_back(model.addFrame(Frame(f.name, f.parent < 0 ? base : ids[f.parent],
                                              placement_of(desc, f.placement), pinocchio::OP_FRAME)));
        data = Data(model);
        perm = {0, 1, 2, 5, 4, 3};
        for (int j = 0; j < desc.n_joints(); ++j) perm.push_back(kBase + j);
        q.resize(model.nq);
        v.resize(model.nv);
        w.resize(model.nv);
    }

    void load(Vector& dst, const double* src) const {
        for (int k = 0; k < dst.size(); ++k) dst[k] = src[perm[k]];
    }
    void store(const Vector& src, double* dst) const {
        for (int k = 0; k < src.size(); ++k) dst[perm[k]] = src[k];
    }
};

Dynamics::Dynamics(const RobotDescription& desc) : impl_(new Impl(desc)), nq_(impl_->model.nq) {}
Dynamics::~Dynamics() = default;

void Dynamics::forward_dynamics(const double* q, const double* qd, const double* force, double* qdd) {
    Impl& m = *impl_;
    m.load(m.q, q);
    m.load(m.v, qd);
    m.load(m.w, force);
    m.store(pinocchio::aba(m.model, m.data, m.q, m.v, m.w), qdd);
}

void Dynamics::inverse_dynamics(const double* q, const double* qd, const double* qdd, double* force) {
    Impl& m = *impl_;
    m.load(m.q, q);
    m.load(m.v, qd);
    m.load(m.w, qdd);
    m.store(pinocchio::rnea(m.model, m.data, m.q, m.v, m.w), force);
}

void Dynamics::free_floating_force(const double* q, const double* qd, const double* qdd_cmd, double* force) {
    // SlidingModeController.free_floating_force: qdd_b = -H_bb^-1 (H_bm qdd_m + c_b), then
    // Q = rnea(q, qd, [qdd_b, qdd_m]) with its base entries set to 0. H and c in paper order
    // (mass_matrix: crba's upper triangle mirrored; bias_forces: nonLinearEffects).
    Impl& m = *impl_;
    const int n = nq_;
    m.load(m.q, q);
    m.load(m.v, qd);
    pinocchio::crba(m.model, m.data, m.q);
    Eigen::MatrixXd chain = m.data.M;
    chain.triangularView<Eigen::StrictlyLower>() = chain.transpose().triangularView<Eigen::StrictlyLower>();
    const Vector c_chain = pinocchio::nonLinearEffects(m.model, m.data, m.q, m.v);
    Eigen::MatrixXd h(n, n);
    Vector c(n), qdd(n);
    for (int i = 0; i < n; ++i) {
        c[i] = c_chain[m.perm[i]];
        for (int j = 0; j < n; ++j) h(i, j) = chain(m.perm[i], m.perm[j]);
        qdd[i] = qdd_cmd[i];
    }
    const Vector rhs = h.block(0, kBase, kBase, n - kBase) * qdd.tail(n - kBase) + c.head(kBase);
    const Vector qdd_base = -h.topLeftCorner(kBase, kBase).partialPivLu().solve(rhs);
    for (int i = 0; i < kBase; ++i) qdd[i] = qdd_base[i];
    inverse_dynamics(q, qd, qdd.data(), force);
    for (int i = 0; i < kBase; ++i) force[i] = 0.0;
}

int Dynamics::end_effectors() const { return static_cast<int>(impl_->ee.size()); }

void Dynamics::end_effector_position(int k, const double* q, double* p) {
    Impl& m = *impl_;
    m.load(m.q, q);
    pinocchio::forwardKinematics(m.model, m.data, m.q);
    const Eigen::Vector3d t = pinocchio::updateFramePlacement(m.model, m.data, m.ee.at(k)).translation();
    for (int a = 0; a < 3; ++a) p[a] = t[a];
}

void Dynamics::end_effector_state(int k, const double* q, const double* qd, double* out) {
    Impl& m = *impl_;
    m.load(m.q, q);
    m.load(m.v, qd);
    const pinocchio::FrameIndex frame = m.ee.at(k);
    pinocchio::forwardKinematics(m.model, m.data, m.q, m.v);
    const SE3& pose = pinocchio::updateFramePlacement(m.model, m.data, frame);
    const auto twist = pinocchio::getFrameVelocity(m.model, m.data, frame, pinocchio::LOCAL_WORLD_ALIGNED);
    const Eigen::Vector3d rpy = pinocchio::rpy::matrixToRpy(pose.rotation());
    for (int a = 0; a < 3; ++a) {
        out[a] = pose.translation()[a];
        out[3 + a] = rpy[a];
        out[6 + a] = twist.linear()[a];
        out[9 + a] = twist.angular()[a];
    }
}

void Dynamics::momentum(const double* q, const double* qd, double* linear, double* angular) {
    Impl& m = *impl_;
    m.load(m.q, q);
    m.load(m.v, qd);
    const auto& hg = pinocchio::computeCentroidalMomentum(m.model, m.data, m.q, m.v);
    for (int a = 0; a < 3; ++a) {
        linear[a] = hg.linear()[a];
        angular[a] = hg.angular()[a];
    }
}

double Dynamics::kinetic_energy(const double* q, const double* qd) {
    Impl& m = *impl_;
    m.load(m.q, q);
    m.load(m.v, qd);
    return pinocchio::computeKineticEnergy(m.model, m.data, m.q, m.v);
}

std::string Dynamics::variant() {
    return std::string(NATIVE_BASE_SPHERICAL ? "base Translation + SphericalZYX" : "base chain PX PY PZ RZ RY RX") +
           ", " NATIVE_COLLECTION_NAME;
}

}  // namespace core
