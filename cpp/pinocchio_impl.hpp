// Shared by the two units that see Pinocchio's headers (model.cpp, dynamics.cpp) and no other.
#pragma once

#include "dynamics.hpp"
#include "pinocchio/multibody.hpp"

// libpinocchio_default.so (cmeel wheels) is built with the C++11 std::string ABI (Model::names, frames): a
// dual-ABI mismatch would corrupt memory rather than fail to link.
#if defined(_GLIBCXX_USE_CXX11_ABI) && !_GLIBCXX_USE_CXX11_ABI
#error "build with _GLIBCXX_USE_CXX11_ABI=1 to match libpinocchio_default.so"
#endif

namespace defic {

struct DynImpl {
  pinocchio::Model model;
  pinocchio::Data data;
  // buffers typed exactly as libpinocchio_default's instantiations take them
  Eigen::VectorXd qa, va, out;
  pinocchio::Data::Matrix6x J;
  Mat3 R;
  Vec3 p;
  explicit DynImpl(pinocchio::Model m);
};

pinocchio::Model model_from_binary(const std::string& bytes);  // model.cpp

}  // namespace defic
