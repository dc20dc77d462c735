"""The methods' compiled code, one module per method (and the MWU rules), each imported where its kernels run:
the method modules hold their parameters, classes and figures without importing numba (see `model.jit`)."""
