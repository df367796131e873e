//! Stub until the foam shapes land.
use super::LabelledSoup;
pub fn parse_foam_builtin(_name: &str) -> Option<Result<LabelledSoup, String>> {
    None
}
