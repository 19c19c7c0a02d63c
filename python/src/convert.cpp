// JSON <-> Python values, Error -> exceptions, NumPy arrays -> the library's inputs.

#include <cstring>

#include <fmt/format.h>

#include "bindings.hpp"

namespace lidarq::python {

py::object to_python(const Json& j) {
  switch (j.type()) {
    case Json::value_t::object: {
      py::dict d;
      for (const auto& [k, v] : j.items()) d[py::str(k)] = to_python(v);
      return d;
    }
    case Json::value_t::array: {
      py::list l;
      for (const auto& v : j) l.append(to_python(v));
      return l;
    }
    case Json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case Json::value_t::boolean: return py::bool_(j.get<bool>());
    case Json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case Json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case Json::value_t::number_float: return py::float_(j.get<double>());
    default: return py::none();
  }
}

Json from_python(py::handle v) {
  if (v.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) return v.cast<int64_t>();
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::dict>(v)) {
    Json j = Json::object();
    for (auto [k, x] : v.cast<py::dict>()) j[py::str(k).cast<std::string>()] = from_python(x);
    return j;
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    Json j = Json::array();
    for (auto x : v) j.push_back(from_python(x));
    return j;
  }
  throw py::type_error(fmt::format("{} is not a JSON value", py::repr(v).cast<std::string>()));
}

namespace {

// The classes add_exceptions made, by the codes they stand for.
struct Exceptions {
  py::object base, invalid_argument, parse, io, device;
};
Exceptions& exceptions() {
  static Exceptions* e = new Exceptions();  // lives as long as the interpreter: never freed
  return *e;
}

py::object make_class(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  py::object cls = py::reinterpret_steal<py::object>(PyErr_NewExceptionWithDoc(
      (std::string("lidarq.") + name).c_str(), doc, bases.ptr(), nullptr));
  if (!cls) throw py::error_already_set();
  m.attr(name) = cls;
  return cls;
}

}  // namespace

void add_exceptions(py::module_& m) {
  Exceptions& e = exceptions();
  e.base = make_class(m, "Error", py::make_tuple(py::handle(PyExc_Exception)),
                      "A lidarq library error: the message is the CLI's; .code is its kind "
                      "(\"invalid_argument\", \"io\", \"parse\", \"unsupported\", \"no_device\", "
                      "\"vulkan\", \"device_lost\", \"out_of_memory\", \"internal\").");
  e.invalid_argument =
      make_class(m, "InvalidArgumentError", py::make_tuple(e.base, py::handle(PyExc_ValueError)),
                 "A value out of range or sizes that do not fit (code \"invalid_argument\").");
  e.parse = make_class(m, "ParseError", py::make_tuple(e.base, py::handle(PyExc_ValueError)),
                       "A file whose contents are malformed (code \"parse\").");
  e.io = make_class(m, "FileError", py::make_tuple(e.base, py::handle(PyExc_OSError)),
                    "A file that could not be opened, read or written (code \"io\").");
  e.device = make_class(m, "DeviceError", py::make_tuple(e.base),
                        "No usable device, a Vulkan failure, a lost device or memory exhausted.");
}

void raise_error(const Error& error) {
  const Exceptions& e = exceptions();
  py::object cls = e.base;
  switch (error.code) {
    case Errc::invalid_argument: cls = e.invalid_argument; break;
    case Errc::parse: cls = e.parse; break;
    case Errc::io: cls = e.io; break;
    case Errc::no_device:
    case Errc::vulkan:
    case Errc::device_lost:
    case Errc::out_of_memory: cls = e.device; break;
    default: break;
  }
  py::object exc = cls(py::str(quote_bytes(error.message)));
  exc.attr("code") = py::str(errc_name(error.code));
  PyErr_SetObject(cls.ptr(), exc.ptr());
  throw py::error_already_set();
}

namespace {

// The conversion rule: any real-number dtype (float, int, uint) is taken; float32 in C order
// as it is, anything else (another dtype, byte order or layout) through one float32 copy.
// Booleans, complex numbers, objects and strings are refused, as is any other shape.
py::array as_float32(py::handle value, const char* what, py::ssize_t ndim, bool* copied) {
  py::module_ np = py::module_::import("numpy");
  py::array a = np.attr("asarray")(value);
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(fmt::format("{}: dtype {} is not a real number type (float, int or uint)",
                                      what, py::str(a.dtype()).cast<std::string>()));
  if (a.ndim() != ndim)
    throw py::value_error(fmt::format("{}: {} dimensions, expected {} (shape {})", what,
                                      a.ndim(), ndim,
                                      py::str(a.attr("shape")).cast<std::string>()));
  const bool as_is = a.dtype().equal(py::dtype::of<float>()) &&
                     (a.flags() & py::array::c_style) &&
                     a.attr("flags").attr("aligned").cast<bool>();
  *copied = !as_is;
  if (as_is) return a;
  return np.attr("ascontiguousarray")(a, py::arg("dtype") = np.attr("float32"));
}

}  // namespace

PointsArg points_arg(py::handle points) {
  PointsArg p;
  p.array = as_float32(points, "points", 2, &p.copied);
  const auto fields = p.array.shape(1);
  if (fields != 4 && fields != 5)
    throw py::value_error(fmt::format(
        "points: shape {}: expected (N, 4) x, y, z, intensity or (N, 5) with the ring",
        py::str(p.array.attr("shape")).cast<std::string>()));
  p.rows.data = static_cast<const float*>(p.array.data());
  p.rows.count = static_cast<std::size_t>(p.array.shape(0));
  p.rows.stride = static_cast<std::size_t>(fields);
  return p;
}

RangeImage image_arg(py::handle range, py::handle intensity, const FrameSetup& setup) {
  bool copied = false;
  py::array r = as_float32(range, "range", 2, &copied);
  py::array g = as_float32(intensity, "intensity", 2, &copied);
  if (r.shape(0) != g.shape(0) || r.shape(1) != g.shape(1))
    throw py::value_error(fmt::format("range has shape {} but intensity {}",
                                      py::str(r.attr("shape")).cast<std::string>(),
                                      py::str(g.attr("shape")).cast<std::string>()));
  // As a .npy frame is read (lidarq::read_frame): the size from the array, the angles from the
  // setup, its beam table only when the image has as many rows.
  RangeImage image;
  image.geometry = setup.read.image_geometry;
  image.geometry.rows = static_cast<int>(r.shape(0));
  image.geometry.cols = static_cast<int>(r.shape(1));
  const auto& table = setup.geometry.row_elevation_deg;
  image.geometry.row_elevation_deg.clear();
  if (!table.empty() && table.size() == static_cast<std::size_t>(image.geometry.rows))
    image.geometry.row_elevation_deg = table;
  const auto n = static_cast<std::size_t>(r.size());
  image.range.resize(n);
  image.intensity.resize(n);
  std::memcpy(image.range.data(), r.data(), n * sizeof(float));
  std::memcpy(image.intensity.data(), g.data(), n * sizeof(float));
  return image;
}

}  // namespace lidarq::python
