#pragma once
// Shared helpers of the maghead Python bindings (python/src/*.cpp): array access, JSON to Python.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "maghead/plausibility.hpp"
#include "maghead/types.hpp"

namespace maghead::python {

namespace py = pybind11;

/// A float64 array as numpy gives it without a copy when it is already float64 and C-contiguous (forcecast
/// converts other dtypes and layouts).
using F64Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// Eigen's Vector3d is three packed doubles, so an (N, 3) C-contiguous float64 array is an array of Vec3.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
static_assert(alignof(Vec3) <= alignof(double), "Vec3 must not need more alignment than double");

/// The rows of an (N, 3) array as Vec3 (no copy). The caller has checked the shape.
inline const Vec3* as_vec3(const F64Array& a) { return reinterpret_cast<const Vec3*>(a.data()); }

/// Number of rows of an array that must be (N, 3); throws InputError naming `name` otherwise.
std::size_t rows_of_n3(const F64Array& a, const char* name);
/// Length of an array that must be (N,); throws InputError naming `name` otherwise.
std::size_t length_of_n(const F64Array& a, const char* name);

/// A JSON value as the equivalent Python object (dict, list, float, int, str, bool, None).
py::object to_python(const nlohmann::json& j);

/// The plausibility hints as Python's heading() and ahrs() warn with them: [(kind, text)], kind "field_unit" or
/// "frame".
inline py::list hint_list(const std::vector<PlausibilityHint>& hints) {
  py::list l;
  for (const auto& h : hints)
    l.append(py::make_tuple(h.kind == PlausibilityHint::Kind::field_unit ? "field_unit" : "frame", h.text));
  return l;
}

/// A new float64 array of shape (n,).
inline py::array_t<double> new_f64(std::size_t n) { return py::array_t<double>(static_cast<py::ssize_t>(n)); }

void bind_field(py::module_& m);
void bind_heading(py::module_& m);
void bind_models(py::module_& m);    // scenario, budget, calibration
void bind_ahrs(py::module_& m);      // AHRS: Ahrs (streaming), ahrs_samples (whole recordings)
void bind_simulate(py::module_& m);  // simulate: a recording from a known motion

}  // namespace maghead::python
