/// The allocator: see Cargo.toml (glibc's malloc returns the solver's large buffers to the
/// system and faults them in again on every iteration).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    swinglab::cli::main()
}
