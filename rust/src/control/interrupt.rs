//! A caller-supplied interrupt hook for long solves, free of any Python dependency.
//!
//! [`with_interrupt`] installs a hook for the duration of a closure on the current thread;
//! the Newton loops call [`interrupted`], which asks the hook at most every
//! [`CHECK_INTERVAL`] (so an expensive hook, e.g. one that takes the Python GIL to run
//! `check_signals`, costs nothing measurable). Without a hook `interrupted` is `false`.

use std::cell::RefCell;
use std::time::{Duration, Instant};

/// Minimum time between two calls of the hook.
pub const CHECK_INTERVAL: Duration = Duration::from_millis(100);

struct Hook {
    ask: Box<dyn Fn() -> bool>,
    last: Instant,
    fired: bool,
}

thread_local! {
    static HOOK: RefCell<Option<Hook>> = const { RefCell::new(None) };
}

/// Run `f` with `hook` as the interrupt hook of this thread: `hook()` returning true makes
/// the running solve stop with [`crate::Error::Interrupted`] (its converged path kept).
/// The previous hook (if any) is restored afterwards.
pub fn with_interrupt<R>(hook: impl Fn() -> bool + 'static, f: impl FnOnce() -> R) -> R {
    let previous = HOOK.with(|h| {
        h.borrow_mut().replace(Hook {
            ask: Box::new(hook),
            last: Instant::now(),
            fired: false,
        })
    });
    struct Restore(Option<Option<Hook>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take().flatten();
            HOOK.with(|h| *h.borrow_mut() = prev);
        }
    }
    let _restore = Restore(Some(previous));
    f()
}

/// Has the hook asked to stop? Cheap: the hook itself runs at most every `CHECK_INTERVAL`;
/// once it has fired, every later call is true.
pub fn interrupted() -> bool {
    HOOK.with(|h| {
        let mut h = h.borrow_mut();
        let Some(hook) = h.as_mut() else {
            return false;
        };
        if hook.fired {
            return true;
        }
        let now = Instant::now();
        if now.duration_since(hook.last) >= CHECK_INTERVAL {
            hook.last = now;
            hook.fired = (hook.ask)();
        }
        hook.fired
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hook_is_asked_and_removed_afterwards() {
        assert!(!interrupted());
        let fired = with_interrupt(
            || true,
            || {
                std::thread::sleep(CHECK_INTERVAL);
                interrupted()
            },
        );
        assert!(fired);
        assert!(!interrupted());
    }
}
