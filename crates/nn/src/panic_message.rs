//! The message of a deliberate panic, for tests of preconditions that panic by design
//! (programmer errors with no `Result` API): a test asserts *which* check failed, not only
//! that something panicked.

use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f`, which must panic, and returns its panic message.
///
/// # Panics
/// If `f` returns normally: the check under test did not fire.
pub(crate) fn panic_message<R>(f: impl FnOnce() -> R) -> String {
    // The closures under test borrow tapes and stores that hold `RefCell`s; nothing observes
    // them after the panic, so unwind safety does not matter here.
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(_) => panic!("expected a panic, but the call returned"),
        Err(payload) => match payload.downcast::<String>() {
            Ok(message) => *message,
            Err(payload) => payload
                .downcast::<&str>()
                .map_or_else(|_| "<a non-string panic>".to_string(), |m| m.to_string()),
        },
    }
}
