//! What `WrenchProjector::project_into` allocates after setup, pinned with a counting global
//! allocator: nothing for an inside `λ_d` (no solver call); exactly one allocation per Clarabel
//! solve (Clarabel 0.11.1 rebuilds one ~400-byte hash table of its internal timers in every
//! `solve`: `Info::reset` → `Timers::reset_timer("solve")` drops the nested timer maps). If a
//! Clarabel upgrade changes that count, this test fails and the module docs must be updated.

use hfmc_core::cone::{
    ConeBlock, ProjectionStatus, ProjectorOptions, WrenchCone, WrenchProjector, cone_margin,
};

use crate::counting_alloc;

use counting_alloc::allocations;

fn check(cone: WrenchCone, inside: &[f64], outside: &[[f64; 8]]) {
    let m = cone.dim();
    let opts = ProjectorOptions {
        time_limit: 10.0, // debug build: keep every solve `Solved`
        ..Default::default()
    };
    let mut p = WrenchProjector::new(cone, opts).unwrap();
    let mut out = vec![0.0; m];
    // warm-up: the first solve may size Clarabel's internal timer maps
    p.project_into(&outside[0][..m], &mut out).unwrap();
    let mut statuses = Vec::with_capacity(64);
    // the inside path never allocates
    let n = allocations(|| {
        for _ in 0..20 {
            let r = p.project_into(inside, &mut out).unwrap();
            statuses.push(r.status);
        }
    });
    assert_eq!(n, 0, "project_into allocated {n} times for an inside λ_d");
    // a Clarabel solve allocates exactly once (its timer map)
    let mut solves = 0;
    let n = allocations(|| {
        for _ in 0..5 {
            for ld in outside {
                let r = p.project_into(&ld[..m], &mut out).unwrap();
                statuses.push(r.status);
                solves += 1;
                assert!(cone_margin(p.cone(), &out).unwrap() >= 0.0);
            }
        }
    });
    eprintln!("{n} allocation(s) in {solves} Clarabel solves");
    assert_eq!(n, solves, "{n} allocations in {solves} solves");
    assert!(statuses.contains(&ProjectionStatus::Inside));
    assert!(
        statuses
            .iter()
            .filter(|s| **s == ProjectionStatus::Solved)
            .count()
            == solves
    );
}

#[test]
fn project_into_allocates_nothing_inside_and_once_per_solve() {
    let pad = |v: &[f64]| {
        let mut a = [0.0; 8];
        a[..v.len()].copy_from_slice(v);
        a
    };
    check(
        WrenchCone::disc_on_sphere(0.050063).unwrap(),
        &[10.0, 0.1, 0.2],
        &[
            pad(&[10.0, 1.0, 0.0]),
            pad(&[-5.0, 0.1, 0.0]),
            pad(&[0.3, -2.0, 7.0]),
        ],
    );
    let mixed = WrenchCone::new(
        5,
        vec![
            ConeBlock::NonNegative { row: 4 },
            ConeBlock::SecondOrder {
                axis: 0,
                tangential: vec![1, 3],
                slope: 0.5,
            },
            ConeBlock::Free { row: 2 },
        ],
    )
    .unwrap();
    check(
        mixed,
        &[1.0, 0.1, -9.0, 0.2, 0.0],
        &[
            pad(&[1.0, 3.0, 2.0, 0.0, -1.0]),
            pad(&[-1.0, 0.0, 2.0, 0.1, 5.0]),
        ],
    );
}
