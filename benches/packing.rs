// placeholder: replaced by the packing benchmark
fn main() {}
