// An independent evaluation of M, C xi_dot and G: the same vehicle built as a MuJoCo model
// (three slide joints, hinges about z, y, x for the Z-Y-X Euler angles, two arm hinges),
// so MuJoCo's own recursive algorithms compute the terms with no code shared with sim/.
#pragma once

#include "control/types.hpp"
#include "sim/model_params.hpp"

#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace amsim::test {

class MujocoOracle {
 public:
  explicit MujocoOracle(const sim::ModelParams& params);
  ~MujocoOracle();
  MujocoOracle(const MujocoOracle&) = delete;
  MujocoOracle& operator=(const MujocoOracle&) = delete;

  // The terms in amsim's coordinate order.
  void evaluate(const Vec8& xi, const Vec8& xi_dot, Mat8& M, Vec8& C_xidot, Vec8& G);

  static std::string xml(const sim::ModelParams& params);

 private:
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
};

}  // namespace amsim::test
