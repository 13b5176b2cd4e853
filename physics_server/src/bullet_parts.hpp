// Internal: the Bullet subclasses the World is built from. Private to the physics library
// (Bullet's headers stay out of the public ones).
#pragma once

#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

namespace hannibal::physics {

// A sphere whose bounding box is padded. The foot is a child of the extension link's
// compound shape, and Bullet drops a compound child's contact manifold as soon as the
// child's bounding box stops touching the other object's, which with a tight box happens
// whenever a loaded foot rises by a micron: contacts would flicker and lose their warm
// start. The padding keeps the manifold (and so a steady contact) alive.
class PaddedSphere : public btSphereShape {
 public:
  PaddedSphere(btScalar radius, btScalar pad) : btSphereShape(radius), pad_(pad) {}
  void getAabb(const btTransform& t, btVector3& aabb_min, btVector3& aabb_max) const override {
    btSphereShape::getAabb(t, aabb_min, aabb_max);
    aabb_min -= btVector3(pad_, pad_, pad_);
    aabb_max += btVector3(pad_, pad_, pad_);
  }

 private:
  btScalar pad_;
};

// A joint servo motor: Bullet's btMultiBodyJointMotor law (velocity target
// kp·(setpoint − q)/dt, clamped to ±max velocity, impulse clamped to ±max force·dt), but
// as a constraint between the link and the fixed world instead of between the multibody
// and itself. The joint Jacobian lives entirely on side A, so this saves the second,
// all-zero, articulated-body solve per row that btMultiBodyJointMotor spends on side B:
// the motors are the largest part of a step.
class ServoMotor : public btMultiBodyConstraint {
 public:
  ServoMotor(btMultiBody* body, int link, btScalar max_impulse)
      : btMultiBodyConstraint(body, nullptr, link, -1, 1, true,
                              MULTIBODY_CONSTRAINT_1DOF_JOINT_MOTOR) {
    m_maxAppliedImpulse = max_impulse;
  }

  void set(btScalar setpoint, btScalar kp, btScalar max_velocity, btScalar max_impulse) {
    setpoint_ = setpoint;
    kp_ = kp;
    max_velocity_ = max_velocity;
    m_maxAppliedImpulse = max_impulse;
  }
  btScalar applied_impulse() const { return m_data.size() > 0 ? m_data[0] : 0.0; }

  void finalizeMultiDof() override {
    allocateJacobiansMultiDof();
    jacobianA(0)[6 + m_bodyA->getLink(m_linkA).m_dofOffset] = 1;
    m_numDofsFinalized = m_jacSizeBoth;
  }

  int getIslandIdA() const override {
    const btMultiBodyLinkCollider* col = m_bodyA->getLink(m_linkA).m_collider;
    if (col == nullptr) col = m_bodyA->getBaseCollider();
    return col != nullptr ? col->getIslandTag() : -1;
  }
  int getIslandIdB() const override { return getIslandIdA(); }

  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override {
    if (m_numDofsFinalized != m_jacSizeBoth) finalizeMultiDof();
    if (m_numDofsFinalized != m_jacSizeBoth || m_maxAppliedImpulse == 0.0) return;
    btMultiBodySolverConstraint& row = rows.expandNonInitializing();
    row.m_orgConstraint = this;
    row.m_orgDofIndex = 0;
    row.m_solverBodyIdA = data.m_fixedBodyId;
    row.m_solverBodyIdB = data.m_fixedBodyId;
    row.m_relpos1CrossNormal.setZero();
    row.m_contactNormal1.setZero();
    row.m_relpos2CrossNormal.setZero();
    row.m_contactNormal2.setZero();
    row.m_angularComponentA.setZero();
    row.m_angularComponentB.setZero();
    const btScalar q = m_bodyA->getJointPos(m_linkA);
    const btScalar rhs =
        btClamped(kp_ * (setpoint_ - q) / info.m_timeStep, -max_velocity_, max_velocity_);
    const btVector3 zero(0, 0, 0);
    fillMultiBodyConstraint(row, data, jacobianA(0), nullptr, zero, zero, zero, zero, 0.0, info,
                            -m_maxAppliedImpulse, m_maxAppliedImpulse, false, 1, false, rhs);
  }

  void debugDraw(btIDebugDraw* /*drawer*/) override {}

 private:
  btScalar setpoint_ = 0.0;
  btScalar kp_ = 0.2;
  btScalar max_velocity_ = 1.0;
};

}  // namespace hannibal::physics
