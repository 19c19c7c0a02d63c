// lidarq._lidarq: the compiled half of the `lidarq` Python package (python/lidarq/__init__.py
// is the documented API over it).

#include "bindings.hpp"
#include "lidarq/frame_setup.hpp"

PYBIND11_MODULE(_lidarq, m) {
  using namespace lidarq::python;
  m.doc() = "lidarq's compiled core; use the lidarq package.";
  m.attr("__version__") = lidarq::lidarq_version();
  add_exceptions(m);
  add_scorer(m);
  add_frames(m);
  add_fleet_support(m);
}
