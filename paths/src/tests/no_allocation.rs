//! No allocation in `sample`: a counting global allocator, on the test thread only.

use std::cell::Cell;

use super::*;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct CountingAlloc;

// SAFETY: forwards to the system allocator; only counts, on the calling thread.
unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = COUNTING.try_with(|c| {
            if c.get() {
                let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
            }
        });
        // SAFETY: the caller's contract, passed on.
        unsafe { std::alloc::System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[test]
fn sample_does_not_allocate() {
    let mut paths = all_builtins();
    for cols in ["t,x,y", "t,x,y,vx,vy", "t,x,y,vx,vy,ax,ay"] {
        paths.push(Path::from_csv("c.csv", &circle_csv(cols)).unwrap());
    }
    let mut sink = 0.0;
    COUNTING.with(|c| c.set(true));
    for p in &paths {
        for i in 0..2000 {
            let s = p.sample(i as f64 * 0.0123 - 1.0);
            sink += s.p[0] + s.v[1] + s.a[0];
        }
    }
    COUNTING.with(|c| c.set(false));
    assert!(sink.is_finite());
    assert_eq!(ALLOCATIONS.with(Cell::get), 0);
    // The counter works.
    COUNTING.with(|c| c.set(true));
    let v = std::hint::black_box(vec![1u8; 10]);
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert_eq!(ALLOCATIONS.with(Cell::get), 1);
}
