//! Wire format (issue 2, in progress).
#![no_std]
