//! `[define]` and `[[state]]`: the section types (the language is in `src/define/`, the
//! evaluation `solver = "evaluate"`).

use serde::{Deserialize, Deserializer};
use toml::Spanned;

use super::{Name, Num, NumVec};

/// `[define]`: the definitions in the order written, each key and value with its span.
#[derive(Debug, Clone)]
pub struct DefineTable {
    pub entries: Vec<(Spanned<String>, Spanned<toml::Value>)>,
}

impl<'de> Deserialize<'de> for DefineTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = DefineTable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of definitions: name = \"expression\"")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut m: A,
            ) -> Result<DefineTable, A::Error> {
                let mut entries = Vec::new();
                while let Some(k) = m.next_key::<Spanned<String>>()? {
                    entries.push((k, m.next_value::<Spanned<toml::Value>>()?));
                }
                Ok(DefineTable { entries })
            }
        }
        d.deserialize_map(V)
    }
}

/// `[[state]]`: one named state of the robot.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDecl {
    /// The state's name (`t0`): definitions are reported as `define.<name>.<def>`.
    pub name: Name,
    /// Joint positions [rad | m].
    pub q: NumVec,
    /// Joint velocities [rad/s | m/s]; zero when omitted.
    pub qdot: Option<NumVec>,
    /// Joint accelerations [rad/s² | m/s²]; zero when omitted.
    pub qddot: Option<NumVec>,
    /// Time [s]; 0 when omitted.
    pub t: Option<Num>,
}
