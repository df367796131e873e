pub const CLUSTER_EDGE: f64 = 0.15;
pub fn cluster(_n: u32, _seed: u64, _h: f64) -> crate::foam::LabelledSoup {
    todo!()
}
