"""A second, independent simulator (see :mod:`independent.sim`) and the acceptance tests run on it."""
