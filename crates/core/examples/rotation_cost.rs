//! Cost of one rotation extraction: scalar cold, scalar warm-started, all lanes warm.
use cardiokin_core::lanes::LANES;
use cardiokin_core::rotation::{nearest_rotation_warm, nearest_rotations};

fn main() {
    let a = [[1.0, 0.02, 0.01], [0.03, 0.05, 0.001], [0.0, 0.01, 0.04]];
    let n = 1_000_000;
    for warm in [false, true] {
        let (mut guess, mut acc) = (f64::NAN, 0.0);
        let t = std::time::Instant::now();
        for k in 0..n {
            let mut b = a;
            b[0][1] += (k % 7) as f64 * 1e-6;
            let (r, l) = nearest_rotation_warm(&b, if warm { guess } else { f64::NAN });
            guess = l;
            acc += r[0][0];
        }
        let ns = t.elapsed().as_secs_f64() * 1e9 / n as f64;
        println!("scalar, warm {warm}: {ns:.1} ns per rotation ({acc})");
    }
    let (mut guess, mut acc) = ([f64::NAN; LANES], 0.0);
    let t = std::time::Instant::now();
    for k in 0..n / LANES {
        let mut b = [a; LANES];
        for (l, m) in b.iter_mut().enumerate() {
            m[0][1] += ((LANES * k + l) % 7) as f64 * 1e-6;
        }
        let (r, l) = nearest_rotations(&b, guess);
        guess = l;
        acc += r[0][0][0];
    }
    println!(
        "{LANES} lanes, warm: {:.1} ns per rotation ({acc})",
        t.elapsed().as_secs_f64() * 1e9 / n as f64
    );
}
