use bgc_reference_models::truck::Truck;
use bgc_runtime::solve::{simulate, Initial, Method, Output, SolveOptions};
use bgc_runtime::Model;
#[test]
fn scratch() {
    let t = Truck::flexible();
    let k = t.prepare(&vec![None; t.info().parameters.len()]);
    for (m, rtol) in [(Method::Tsit45, 1e-10), (Method::Bdf, 1e-10), (Method::Bdf, 1e-8), (Method::Esdirk34, 1e-8)] {
        let st = std::time::Instant::now();
        let o = SolveOptions { method: m, rtol, atol: 1e-10, t_end: 60.0, output: Output::Grid(0.01), initial: Initial::Default, ..SolveOptions::default() };
        let s = simulate(&t, &k, &o).unwrap();
        let eq = simulate(&t, &k, &SolveOptions { initial: Initial::Equilibrium, t_end: 0.01, ..o.clone() }).unwrap();
        let d: f64 = eq.states[0].iter().zip(&s.states[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("{m:?} {rtol}: {:?} fail {:?} v60 {} time {:?}; runtime eq vs own max diff {d:e}", s.stats, s.failure, s.outputs.last().unwrap()[0], st.elapsed());
    }
}
