"""Image files, image comparison (idiff's rules) and the pytest plugin for image-regression tests."""
