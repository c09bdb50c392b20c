//! Workspace integration tests: they live in `tests/tests/` and reach across crates
//! (sim → bytes → decoder → fusion, and the QEMU firmware end to end).
