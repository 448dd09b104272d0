// placeholder: replaced by the fem benchmark
fn main() {}
