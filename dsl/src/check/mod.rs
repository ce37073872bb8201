//! Name resolution, shape inference and checking of a parsed model.
