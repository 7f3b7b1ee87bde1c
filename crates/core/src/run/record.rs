//! A record type with named fields plus every unknown field kept in order, without serde's
//! `flatten` (which buffers each entry and costs a third of evaluation time on large runs).

/// Declares a struct whose listed fields are read by name and whose other fields land in
/// `extra: serde_json::Map` and are written back after the listed ones.
/// Fields are `name: Type = "json key"`, with `required` or `default EXPR`.
macro_rules! record {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                $(#[$fmeta:meta])*
                $field:ident : $ty:ty = $key:literal, $kind:ident $($def:expr)?;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
            /// Every other field, preserved on rewrite.
            pub extra: serde_json::Map<String, serde_json::Value>,
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                use serde::ser::SerializeMap;
                let mut m = s.serialize_map(None)?;
                $( m.serialize_entry($key, &self.$field)?; )*
                for (k, v) in &self.extra {
                    m.serialize_entry(k, v)?;
                }
                m.end()
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl<'de> serde::de::Visitor<'de> for V {
                    type Value = $name;
                    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                        f.write_str(concat!("an object with ", $("\"", $key, "\" ",)* ))
                    }
                    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<$name, A::Error> {
                        $( let mut $field: Option<$ty> = None; )*
                        let mut extra = serde_json::Map::new();
                        while let Some($crate::run::record::Key(key)) = map.next_key()? {
                            match key.as_ref() {
                                $( $key => $field = Some(map.next_value()?), )*
                                _ => {
                                    let v: serde_json::Value = map.next_value()?;
                                    extra.insert(key.into_owned(), v);
                                }
                            }
                        }
                        Ok($name {
                            $( $field: $crate::run::record::record!(@value $field, $key, $kind $($def)?), )*
                            extra,
                        })
                    }
                }
                d.deserialize_map(V)
            }
        }
    };
    (@value $field:ident, $key:literal, required) => {
        match $field {
            Some(v) => v,
            None => return Err(serde::de::Error::missing_field($key)),
        }
    };
    (@value $field:ident, $key:literal, default $def:expr) => {
        $field.unwrap_or_else(|| $def)
    };
}

pub(crate) use record;

/// A field name, borrowed from the input when it holds no escapes. (serde's own
/// `Cow<str>` always copies: one allocation per key, most of the allocations of a large
/// evaluation.)
pub struct Key<'de>(pub std::borrow::Cow<'de, str>);

impl<'de> serde::Deserialize<'de> for Key<'de> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a field name")
            }
            fn visit_borrowed_str<E: serde::de::Error>(self, v: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(std::borrow::Cow::Borrowed(v)))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Key<'de>, E> {
                Ok(Key(std::borrow::Cow::Owned(v.to_owned())))
            }
            fn visit_string<E: serde::de::Error>(self, v: String) -> Result<Key<'de>, E> {
                Ok(Key(std::borrow::Cow::Owned(v)))
            }
        }
        d.deserialize_str(V)
    }
}

#[cfg(test)]
mod tests {
    use super::Key;

    #[test]
    fn keys_borrow_unless_escaped() {
        let plain: Key<'_> = serde_json::from_str("\"time\"").unwrap();
        assert!(matches!(plain.0, std::borrow::Cow::Borrowed("time")));
        let escaped: Key<'_> = serde_json::from_str("\"ti\\u006de\"").unwrap();
        assert_eq!(escaped.0, "time");
        // Records still read escaped keys and keep unknown ones.
        let e: crate::run::LogEntry =
            serde_json::from_str(r#"{"t\u0069me": "0'2", "subtask_list": [], "x\"y": 1}"#).unwrap();
        assert_eq!(e.time, "0'2");
        assert_eq!(e.extra["x\"y"], 1);
    }
}
