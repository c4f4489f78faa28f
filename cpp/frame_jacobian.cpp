// computeFrameJacobian as pin's Python binding calls it: libpinocchio_default's own instantiation
// <double, 0, JointCollectionDefaultTpl, VectorXd, Matrix6x>. The template is inline in frames.hxx, and GCC
// instantiates an inline template here even under its extern declaration (+16 s of compile, and code that
// need not round as the library's does). This unit therefore sees only the template's declaration, never its
// body: the call goes to the library's symbol, and the law's Jacobian is bit for bit the one the Python law
// gets. (getFrameJacobian after computeJointJacobians, which the plant calls, agrees with it to 1e-16.)
#include "pinocchio_impl.hpp"

#ifdef PINOCCHIO_ALGORITHM_FRAMES_HPP
#error "frame_jacobian.cpp must not see pinocchio/algorithm/frames.hpp (its inline body would be instantiated)"
#endif

namespace pinocchio {
template <typename Scalar, int Options, template <typename, int> class JointCollectionTpl, typename ConfigVectorType,
          typename Matrix6xLike>
void computeFrameJacobian(const ModelTpl<Scalar, Options, JointCollectionTpl>& model,
                          DataTpl<Scalar, Options, JointCollectionTpl>& data,
                          const Eigen::MatrixBase<ConfigVectorType>& q, const FrameIndex frame_id,
                          const ReferenceFrame reference_frame, const Eigen::MatrixBase<Matrix6xLike>& J);
}  // namespace pinocchio

namespace defic {

void Dyn::frame_jacobian(const CRef& q, int frame) {
  DynImpl& d = *p_;
  d.qa = q;  // VectorXd, as instantiated
  d.J.setZero();
  pinocchio::computeFrameJacobian(d.model, d.data, d.qa, pinocchio::FrameIndex(frame), pinocchio::LOCAL_WORLD_ALIGNED,
                                  d.J);
  const pinocchio::SE3& M = d.data.oMf[std::size_t(frame)];
  d.R = M.rotation();
  d.p = M.translation();
}

}  // namespace defic
