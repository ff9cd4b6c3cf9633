// Contiguous C++ arrays handed to Python as numpy arrays: shared by the plugin's engines' Python API.
#pragma once

#include <boost/python.hpp>

#include <cstddef>

namespace yade {
namespace tbbm_numpy {

	// A contiguous array as a numpy array of shape (n,) or (n, cols), a copy owned by numpy.
	template <class T> boost::python::object array(const T* data, std::size_t n, std::size_t cols, const char* dtype)
	{
		namespace py = boost::python;
		const std::size_t bytes = n * cols * sizeof(T);
		PyObject*         raw   = PyBytes_FromStringAndSize(reinterpret_cast<const char*>(data), Py_ssize_t(bytes));
		py::object        buf { py::handle<>(raw) };
		py::object        np  = py::import("numpy");
		py::object        a   = np.attr("frombuffer")(buf, dtype).attr("copy")();
		return cols == 1 ? a : a.attr("reshape")(n, cols);
	}

} // namespace tbbm_numpy
} // namespace yade
