// placeholder: replaced by the fft benchmark
fn main() {}
