// The plant's equations of motion behind one interface, for the simulation: the paper
// vehicle's closed form (sim::Model, 8 coordinates, the fast path) or any rigid-body tree
// (sim::TreeModel, 6 + n coordinates, a URDF vehicle). Immutable once built; holds one of
// the two by value, so a simulation copies no pointer it does not own.
#pragma once

#include "sim/model.hpp"
#include "sim/tree_model.hpp"

#include <variant>

namespace amsim::sim {

// The model's terms at one state, for both paths (only the active path's part is used).
struct VehicleTerms {
  ModelTerms closed{};
  InertiaFactor factor{};  // the closed form's M factored at that state
  TreeTerms tree{};
};

// M(xi), C(xi, xi_dot) xi_dot and G(xi), sized 6 + n.
struct VehicleDynamics {
  MatN M;
  VecN C_xidot;
  VecN G;
};

class VehicleModel {
 public:
  explicit VehicleModel(const Model& closed_form) : model_(closed_form) {}
  explicit VehicleModel(const TreeModel& tree) : model_(tree) {}

  int coordinates() const;
  bool closedForm() const { return model_.index() == 0; }
  const Model* closedFormModel() const { return std::get_if<Model>(&model_); }
  const TreeModel* treeModel() const { return std::get_if<TreeModel>(&model_); }

  // The terms at (xi, xi_dot), the closed form's inertia factored there too.
  void computeTerms(const VecN& xi, const VecN& xi_dot, VehicleTerms& terms) const;
  void dynamics(const VehicleTerms& terms, VehicleDynamics& out) const;
  void evaluate(const VecN& xi, const VecN& xi_dot, VehicleDynamics& out) const;
  // xi_ddot = M^-1 (force - C xi_dot - G), at a state whose terms are known or from scratch
  // (an integrator stage).
  void forwardDynamics(const VehicleTerms& terms, const VecN& force, VecN& xi_ddot) const;
  void forwardDynamics(const VecN& xi, const VecN& xi_dot, const VecN& force, VecN& xi_ddot) const;
  // x = M^-1 rhs at the state of `terms`.
  void solveInertia(const VehicleTerms& terms, const VecN& rhs, VecN& x) const;

 private:
  std::variant<Model, TreeModel> model_;
};

}  // namespace amsim::sim
