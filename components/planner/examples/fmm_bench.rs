//! Stand-alone `bench fmm` (same arguments as `trihelper bench fmm`), so the solver can be
//! measured without building the whole workspace:
//! `cargo run --release -p th-planner --example fmm_bench -- --grid g.pgm --goal 240,240 --repeat 50`.

fn main() {
    let opts = match th_planner::bench::BenchOptions::parse(std::env::args().skip(1)) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    match th_planner::bench::run(&opts, &mut std::io::stderr()) {
        Ok(report) => println!("{}", report.to_json()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    }
}
