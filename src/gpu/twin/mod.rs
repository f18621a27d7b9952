//! CPU twins of the GPU stages (being written).
