//! Discrete element engine: polydisperse spheres and rigid clumps with Hertz-Mindlin contacts,
//! periodic boxes, walls and the shear cells of thesis Ch. 3.
