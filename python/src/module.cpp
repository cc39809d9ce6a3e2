// The extension module maghead._maghead: exceptions, version, and the helpers shared by the bindings. The public
// API (argument checking, broadcasting, dates, dicts) is the Python package python/maghead/, which calls these.
#include <fmt/format.h>

#include <cstdint>
#include <string>

#include "common.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"
#include "maghead/pipeline.hpp"

#ifndef MAGHEAD_VERSION
#error "MAGHEAD_VERSION must be defined by the build (python/CMakeLists.txt)"
#endif

namespace maghead::python {

std::size_t rows_of_n3(const F64Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(fmt::format("{}: expected an array of shape (N, 3), got {} dimension(s){}", name, a.ndim(),
                                 a.ndim() == 2 ? fmt::format(" of shape ({}, {})", a.shape(0), a.shape(1)) : ""));
  return static_cast<std::size_t>(a.shape(0));
}

std::size_t length_of_n(const F64Array& a, const char* name) {
  if (a.ndim() != 1)
    throw InputError(fmt::format("{}: expected an array of shape (N,), got {} dimensions", name, a.ndim()));
  return static_cast<std::size_t>(a.shape(0));
}

py::object to_python(const nlohmann::json& j) {
  using V = nlohmann::json::value_t;
  switch (j.type()) {
    case V::null:
      return py::none();
    case V::boolean:
      return py::bool_(j.get<bool>());
    case V::number_integer:
      return py::int_(j.get<std::int64_t>());
    case V::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case V::number_float:
      return py::float_(j.get<double>());
    case V::string:
      return py::str(j.get_ref<const std::string&>());
    case V::array: {
      py::list l;
      for (const auto& e : j) l.append(to_python(e));
      return l;
    }
    case V::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = to_python(it.value());
      return d;
    }
    default:
      return py::none();  // binary and discarded values do not occur in maghead's documents
  }
}

}  // namespace maghead::python

PYBIND11_MODULE(_maghead, m) {
  namespace py = pybind11;
  using namespace maghead::python;
  m.doc() = "maghead C++ core (use the maghead package, not this module)";
  m.attr("__version__") = MAGHEAD_VERSION;

  // InputError: a ValueError whose message is the library's (the same text the CLI prints after "maghead: ").
  auto& input_error = py::register_exception<maghead::InputError>(m, "InputError", PyExc_ValueError);
  // A date outside the model's validity: the message with the hint the CLI gives, in Python's words.
  // NOLINTNEXTLINE(performance-unnecessary-value-param): pybind11 takes void (*)(std::exception_ptr)
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const maghead::geomag::OutsideValidity& e) {
      const std::string msg = std::string(e.what()) + " (extrapolate=True evaluates it anyway)";
      PyErr_SetString(py::module_::import("maghead._maghead").attr("InputError").ptr(), msg.c_str());
    }
  });
  (void)input_error;

  py::dict flags;
  for (int i = 0; i < maghead::kFlagCount; ++i) flags[py::str(maghead::flag_name(i))] = 1u << i;
  m.attr("FLAGS") = flags;

  bind_field(m);
  bind_heading(m);
  bind_models(m);
  bind_ahrs(m);
  bind_simulate(m);
}
