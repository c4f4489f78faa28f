// The model handed over as data: Pinocchio's own binary archive of the reduced pinocchio.Model, written in
// Python by model.saveToBinary(pin.serialization.StreamBuffer()). No boost.python object crosses over.
// libpinocchio_default ships no boost.serialization instantiations: this unit makes them (one archive type).
#include "pinocchio_impl.hpp"

#include <boost/archive/binary_iarchive.hpp>
#include <boost/iostreams/device/array.hpp>
#include <boost/iostreams/stream.hpp>

#include "pinocchio/serialization.hpp"

namespace defic {

pinocchio::Model model_from_binary(const std::string& bytes) {
  pinocchio::Model model;
  boost::iostreams::stream<boost::iostreams::array_source> is(bytes.data(), bytes.size());
  boost::archive::binary_iarchive ia(is);
  ia >> model;
  return model;
}

}  // namespace defic
