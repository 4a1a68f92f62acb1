fn main() {
    println!("stance");
}
