//! Library side of `stance pendulum bounds|pose`: JSON-ready results, clear errors.
