#include "sim/vehicle_model.hpp"

namespace amsim::sim {

namespace {

// The closed form's fixed-size view of a vector of the paper vehicle's 8 coordinates.
Eigen::Map<const Vec8> fixed(const VecN& v) { return Eigen::Map<const Vec8>(v.data()); }

void copyOut(const Vec8& from, VecN& to) {
  to.resize(kDof);
  Eigen::Map<Vec8>(to.data()) = from;
}

}  // namespace

int VehicleModel::coordinates() const {
  if (const TreeModel* tree = treeModel()) return tree->coordinates();
  return kDof;
}

void VehicleModel::computeTerms(const VecN& xi, const VecN& xi_dot, VehicleTerms& terms) const {
  if (const Model* m = closedFormModel()) {
    m->computeTerms(fixed(xi), fixed(xi_dot), terms.closed);
    m->factorInertia(terms.closed, terms.factor);
  } else {
    treeModel()->computeTerms(xi, xi_dot, terms.tree);
  }
}

void VehicleModel::dynamics(const VehicleTerms& terms, VehicleDynamics& out) const {
  if (const Model* m = closedFormModel()) {
    Dynamics d;
    m->dynamics(terms.closed, d);
    out.M = d.M;
    copyOut(d.C_xidot, out.C_xidot);
    copyOut(d.G, out.G);
  } else {
    TreeDynamics d;
    treeModel()->dynamics(terms.tree, d);
    out.M = d.M;
    out.C_xidot = d.C_xidot;
    out.G = d.G;
  }
}

void VehicleModel::evaluate(const VecN& xi, const VecN& xi_dot, VehicleDynamics& out) const {
  VehicleTerms terms;
  computeTerms(xi, xi_dot, terms);
  dynamics(terms, out);
}

void VehicleModel::forwardDynamics(const VehicleTerms& terms, const VecN& force, VecN& xi_ddot) const {
  if (const Model* m = closedFormModel()) {
    Vec8 a;
    m->forwardDynamics(terms.closed, terms.factor, fixed(force), a);
    copyOut(a, xi_ddot);
  } else {
    treeModel()->forwardDynamics(terms.tree, force, xi_ddot);
  }
}

void VehicleModel::forwardDynamics(const VecN& xi, const VecN& xi_dot, const VecN& force,
                                   VecN& xi_ddot) const {
  if (const Model* m = closedFormModel()) {
    Vec8 a;
    m->forwardDynamics(fixed(xi), fixed(xi_dot), fixed(force), a);
    copyOut(a, xi_ddot);
  } else {
    treeModel()->forwardDynamics(xi, xi_dot, force, xi_ddot);
  }
}

void VehicleModel::solveInertia(const VehicleTerms& terms, const VecN& rhs, VecN& x) const {
  if (const Model* m = closedFormModel()) {
    Vec8 out;
    m->solveInertia(terms.closed, terms.factor, fixed(rhs), out);
    copyOut(out, x);
  } else {
    treeModel()->solveInertia(terms.tree, rhs, x);
  }
}

}  // namespace amsim::sim
