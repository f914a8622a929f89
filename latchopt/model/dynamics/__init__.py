"""One shock event: the compiled kernel, its Python driver and the scipy references."""
