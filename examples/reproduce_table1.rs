//! What `tvpr demo` does, from Rust: the Table 1 study on the synthetic world (generated into
//! `.cache/demo` on the first run, reused afterwards), every classical preprocessor and
//! the translator rows of any model in `data/models/`; prints the table and writes the report
//! files into `.cache/demo/report`.
//!
//! ```text
//! cargo run --release --example reproduce_table1 [-- --quick]
//! ```

use thermal_vpr::eval::{write_outputs, Demo, DemoConfig};

fn main() -> thermal_vpr::Result<()> {
    let cache = std::path::Path::new(".cache/demo");
    let config = if std::env::args().any(|a| a == "--quick") {
        DemoConfig::reduced(cache)
    } else {
        DemoConfig::standard(cache)
    };
    let outcome = Demo::new(config)?.run(&thermal_vpr::NoProgress)?;
    write_outputs(&outcome.result, &cache.join("report"))?;
    print!("{}", outcome.render());
    println!("\n{:.1} s", outcome.timings.total_s);
    Ok(())
}
