// The true plant as an ODE in x = [xi, xi_dot]:
//   xi_ddot = M(xi)^-1 (u + f(t) - C(xi, xi_dot) xi_dot - G(xi))
// with the control u held constant over the interval being integrated.
#pragma once

#include "sim/disturbance.hpp"
#include "sim/vehicle_model.hpp"

#include <boost/numeric/odeint/util/is_resizeable.hpp>

#include <array>
#include <cstddef>
#include <limits>

namespace amsim::sim {

// x = [xi, xi_dot] for a vehicle of n coordinates: 2 (6 + n) doubles stored inline (the
// default is the paper vehicle's 16). A range for Boost.Odeint, resizeable so that its
// steppers size their stage states like the state they are given, never on the heap.
class PlantState {
 public:
  using value_type = double;
  using iterator = double*;
  using const_iterator = const double*;

  PlantState() = default;
  explicit PlantState(int coordinates) : size_(2 * coordinates) {}

  int coordinates() const { return size_ / 2; }
  std::size_t size() const { return static_cast<std::size_t>(size_); }
  void resize(std::size_t n) { size_ = static_cast<int>(n); }
  double* data() { return values_.data(); }
  const double* data() const { return values_.data(); }
  double& operator[](std::size_t i) { return values_[i]; }
  double operator[](std::size_t i) const { return values_[i]; }
  iterator begin() { return values_.data(); }
  iterator end() { return values_.data() + size_; }
  const_iterator begin() const { return values_.data(); }
  const_iterator end() const { return values_.data() + size_; }

 private:
  std::array<double, 2 * kMaxCoordinates> values_{};
  int size_ = 2 * kDof;
};

inline Eigen::Map<const Eigen::VectorXd> positions(const PlantState& x) {
  return Eigen::Map<const Eigen::VectorXd>(x.data(), x.coordinates());
}
inline Eigen::Map<const Eigen::VectorXd> velocities(const PlantState& x) {
  return Eigen::Map<const Eigen::VectorXd>(x.data() + x.coordinates(), x.coordinates());
}
inline Eigen::Map<Eigen::VectorXd> positions(PlantState& x) {
  return Eigen::Map<Eigen::VectorXd>(x.data(), x.coordinates());
}
inline Eigen::Map<Eigen::VectorXd> velocities(PlantState& x) {
  return Eigen::Map<Eigen::VectorXd>(x.data() + x.coordinates(), x.coordinates());
}

// The disturbance at the last time it was evaluated. RK4 evaluates it twice at an
// interval's midpoint, and the sample at the interval's end is where its last stage was;
// f(t) is a function of time only, so a repeated time reuses the value. Whoever changes
// the disturbance calls forget().
struct DisturbanceMemo {
  double t = std::numeric_limits<double>::quiet_NaN();
  VecN f = VecN::Zero(kDof);

  const VecN& at(const Disturbance& disturbance, double time) {
    if (time != t) {
      f = disturbance.at(time);
      t = time;
    }
    return f;
  }
  void forget() { t = std::numeric_limits<double>::quiet_NaN(); }
};

struct PlantSystem {
  const VehicleModel& model;
  const Disturbance& disturbance;
  const VecN& u;
  DisturbanceMemo* memo = nullptr;  // optional: reuse f(t) at repeated stage times

  // The odeint system signature.
  void operator()(const PlantState& x, PlantState& dxdt, double t) const;
};

}  // namespace amsim::sim

namespace boost::numeric::odeint {
template <>
struct is_resizeable<amsim::sim::PlantState> {
  using type = boost::true_type;
  static const bool value = type::value;
};
}  // namespace boost::numeric::odeint
