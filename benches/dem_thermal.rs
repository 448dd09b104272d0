// placeholder: replaced by the dem_thermal benchmark
fn main() {}
