//! Robots from URDF and rigid-body algorithms generic over the scalar type.
