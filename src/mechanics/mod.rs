//! Quasi-static mechanics of the periodic tissue: assembly and Newton solver.
