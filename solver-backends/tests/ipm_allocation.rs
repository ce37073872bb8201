//! The iteration does not allocate: a counting global allocator records the number of
//! allocations at every iteration callback; after the first iteration it must not change
//! (the problem's own callbacks allocate nothing). Run with `--release`.

mod ipm_common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use brace_solvers::ipm::IpmSolver;
use brace_solvers::{IterationInfo, Solver, Status};
use ipm_common::Pendulum;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn iterations_do_not_allocate() {
    for strategy in ["monotone", "adaptive"] {
        let mut nlp = Pendulum::new(200, 10.0);
        let mut solver = IpmSolver::default();
        solver.set_option("print_level", "0").unwrap();
        solver.set_option("mu_strategy", strategy).unwrap();
        let mut counts = Vec::with_capacity(1000);
        let mut cb = |_: &IterationInfo| {
            if counts.len() < counts.capacity() {
                counts.push(ALLOCATIONS.load(Ordering::Relaxed));
            }
            true
        };
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        let sol = solver.solve(&mut nlp, Some(&mut cb)).unwrap();
        assert_eq!(sol.status, Status::Optimal);
        assert!(counts.len() > 5);
        assert!(
            counts[0] > before,
            "the counter sees the set-up allocations"
        );
        let growth: Vec<usize> = counts.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(
            growth[1..].iter().all(|&g| g == 0),
            "{strategy}: allocations per iteration {growth:?}"
        );
    }
}
