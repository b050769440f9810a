//! Method="BDF" on the reference problems of the CVODE 6.4.1 reference runs (fixtures/bdf/), integration only: the
//! simulation is built outside the timed part, so the times compare with CVODE's solve
//! times from the CVODE 6.4.1 reference runs' harness (`fixtures/reference_runs/README.md`; `cvode_anchor --problem … --reps 5`, run back to back).

mod common;

use common::{bench_problem, fixture};
use criterion::{criterion_group, criterion_main, Criterion};

fn reference_problems(c: &mut Criterion) {
    for name in ["robertson", "robertson_classic", "vdp1000", "brusselator1d", "chain200"] {
        bench_problem(c, &format!("bdf/{name}"), &fixture(&format!("bdf/{name}.xml")));
    }
    let spgmr = |name: &str, prec: &str| {
        fixture(&format!("bdf/{name}.xml"))
            .replace(r#"<Jacobian Type="band"/>"#, r#"<Jacobian Type="none"/>"#)
            .replace(r#"Type="BAND""#, &format!(r#"Type="SPGMR" Preconditioner="{prec}""#))
    };
    for prec in ["none", "jacobi", "block_tridiagonal"] {
        bench_problem(c, &format!("bdf/chain200_spgmr_{prec}"), &spgmr("chain200", prec));
    }
}

fn config() -> Criterion {
    common::criterion_config(10, 500, 3)
}

criterion_group! { name = benches; config = config(); targets = reference_problems }
criterion_main!(benches);
