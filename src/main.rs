fn main() {
    println!("terracover: under construction");
}
