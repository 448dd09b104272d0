// placeholder: replaced by the dem_elastic benchmark
fn main() {}
