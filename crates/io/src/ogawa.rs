//! Ogawa, the binary container under Alembic `.abc` files: a tree of *groups* (lists of
//! children) and *data* blocks (byte strings), addressed by absolute file offsets.
//!
//! Layout (all integers little-endian):
//!
//! ```text
//! 0   "Ogawa"            5 bytes of magic
//! 5   0xff               frozen flag (0x00 while a writer is still going; refused)
//! 6   0x00 0x01          container version 1
//! 8   u64                offset of the root group
//! group at p:  u64 n, then n u64 child words
//! data  at p:  u64 size, then size bytes
//! ```
//!
//! A child word with the top bit set is a data block at `word & !TOP_BIT`, otherwise a
//! group at `word`; the words `TOP_BIT` and `0` are the empty data and the empty group
//! (nothing is stored for them). The writer here lays every node out after its children,
//! depth first, so the bytes depend only on the tree.
//!
//! The reader checks every offset and count against the file's length before using it and
//! never recurses (callers walk the tree with their own depth limit), so malformed input
//! gives an error naming the byte where it went wrong.

use crate::error::Location;
use crate::IoError;

const MAGIC: &[u8; 5] = b"Ogawa";
const HEADER_LEN: usize = 16;
const TOP_BIT: u64 = 1 << 63;

/// A node of the tree to write.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Node {
    /// A group of children (an empty list is written as the empty group).
    Group(Vec<Node>),
    /// A data block (an empty one is written as the empty data).
    Data(Vec<u8>),
}

/// Serialises a tree whose root is `root` into a complete, frozen Ogawa file.
pub(crate) fn encode(root: &[Node]) -> Vec<u8> {
    let mut out = Vec::with_capacity(1 << 16);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[0xff, 0x00, 0x01]);
    out.extend_from_slice(&[0u8; 8]);
    let root_pos = write_group(&mut out, root);
    out[8..16].copy_from_slice(&root_pos.to_le_bytes());
    out
}

/// Writes `node` and returns the child word that refers to it.
fn write_node(out: &mut Vec<u8>, node: &Node) -> u64 {
    match node {
        Node::Group(children) => write_group(out, children),
        Node::Data(bytes) if bytes.is_empty() => TOP_BIT,
        Node::Data(bytes) => {
            let pos = out.len() as u64;
            out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
            out.extend_from_slice(bytes);
            pos | TOP_BIT
        }
    }
}

fn write_group(out: &mut Vec<u8>, children: &[Node]) -> u64 {
    if children.is_empty() {
        return 0;
    }
    let words: Vec<u64> = children.iter().map(|c| write_node(out, c)).collect();
    let pos = out.len() as u64;
    out.extend_from_slice(&(words.len() as u64).to_le_bytes());
    for w in words {
        out.extend_from_slice(&w.to_le_bytes());
    }
    pos
}

/// A child of a group, as read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Child {
    /// A group at this offset (0: the empty group).
    Group(u64),
    /// A data block at this offset (`None`: the empty data).
    Data(Option<u64>),
}

/// Reads groups and data blocks of an Ogawa file held in memory.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    name: &'a str,
}

impl<'a> Reader<'a> {
    /// Checks the header and returns the reader and the root group's offset.
    pub(crate) fn new(bytes: &'a [u8], name: &'a str) -> Result<(Self, u64), IoError> {
        let r = Reader { bytes, name };
        if bytes.len() < HEADER_LEN || &bytes[..5] != MAGIC {
            return Err(r.err(0, "not an Alembic Ogawa file (no \"Ogawa\" magic in the first 16 bytes)"));
        }
        if bytes[5] != 0xff {
            return Err(r.err(5, "the file was not finished (Ogawa frozen flag is not set)"));
        }
        let version = u16::from_be_bytes([bytes[6], bytes[7]]);
        if version != 1 {
            return Err(IoError::unsupported(name, Location::Byte(6), format!("Ogawa container version {version}")));
        }
        let root = r.u64_at(8)?;
        Ok((r, root))
    }

    /// The name errors are labelled with.
    pub(crate) fn name(&self) -> &'a str {
        self.name
    }

    pub(crate) fn err(&self, at: u64, message: impl Into<String>) -> IoError {
        IoError::format(self.name, Location::Byte(at), message)
    }

    fn u64_at(&self, at: u64) -> Result<u64, IoError> {
        let start = usize::try_from(at).ok().filter(|&s| s.checked_add(8).is_some_and(|e| e <= self.bytes.len()));
        let start = start.ok_or_else(|| self.err(at, "offset points past the end of the file"))?;
        Ok(u64::from_le_bytes(self.bytes[start..start + 8].try_into().expect("8 bytes")))
    }

    /// The children of the group at `pos` (the empty group has none).
    pub(crate) fn group(&self, pos: u64) -> Result<Vec<Child>, IoError> {
        if pos == 0 {
            return Ok(Vec::new());
        }
        if pos < HEADER_LEN as u64 {
            return Err(self.err(pos, "group offset points into the file header"));
        }
        let n = self.u64_at(pos)?;
        let room = (self.bytes.len() as u64).saturating_sub(pos + 8) / 8;
        if n > room {
            return Err(self.err(pos, format!("group claims {n} children but only {room} fit in the file")));
        }
        (0..n)
            .map(|i| {
                let w = self.u64_at(pos + 8 + 8 * i)?;
                Ok(if w & TOP_BIT != 0 {
                    let at = w & !TOP_BIT;
                    Child::Data(if at == 0 { None } else { Some(at) })
                } else {
                    Child::Group(w)
                })
            })
            .collect()
    }

    /// The bytes of the data block at `pos` (`None`: the empty data).
    pub(crate) fn data(&self, pos: Option<u64>) -> Result<&'a [u8], IoError> {
        let Some(pos) = pos else { return Ok(&[]) };
        if pos < HEADER_LEN as u64 {
            return Err(self.err(pos, "data offset points into the file header"));
        }
        let size = self.u64_at(pos)?;
        let start = pos + 8;
        let left = self.bytes.len() as u64 - start;
        if size > left {
            return Err(
                self.err(pos, format!("data block of {size} bytes runs past the end of the file ({left} left)"))
            );
        }
        Ok(&self.bytes[start as usize..(start + size) as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_round_trips_with_empty_nodes() {
        let tree = vec![
            Node::Data(vec![1, 2, 3]),
            Node::Group(vec![Node::Data(vec![]), Node::Group(vec![]), Node::Data(b"abc".to_vec())]),
            Node::Data(vec![]),
        ];
        let bytes = encode(&tree);
        assert_eq!(&bytes[..8], b"Ogawa\xff\x00\x01");
        let (r, root) = Reader::new(&bytes, "t").unwrap();
        let kids = r.group(root).unwrap();
        assert_eq!(kids.len(), 3);
        let Child::Data(d0) = kids[0] else { panic!("{kids:?}") };
        assert_eq!(r.data(d0).unwrap(), &[1, 2, 3]);
        assert_eq!(kids[2], Child::Data(None));
        let Child::Group(g) = kids[1] else { panic!("{kids:?}") };
        let inner = r.group(g).unwrap();
        assert_eq!(inner[0], Child::Data(None));
        assert_eq!(inner[1], Child::Group(0));
        let Child::Data(d) = inner[2] else { panic!() };
        assert_eq!(r.data(d).unwrap(), b"abc");
        // Deterministic: same tree, same bytes.
        assert_eq!(encode(&tree), bytes);
    }

    #[test]
    fn bad_headers_and_offsets_are_errors_naming_the_byte() {
        let bytes = encode(&[Node::Data(vec![7; 4])]);
        let e = Reader::new(&bytes[..10], "short.abc").err().unwrap().to_string();
        assert!(e.contains("short.abc") && e.contains("Ogawa"), "{e}");
        let mut unfrozen = bytes.clone();
        unfrozen[5] = 0;
        assert!(Reader::new(&unfrozen, "u").err().unwrap().to_string().contains("not finished"));
        let mut huge = bytes.clone();
        let root = u64::from_le_bytes(huge[8..16].try_into().unwrap()) as usize;
        huge[root..root + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        let (r, root) = Reader::new(&huge, "h").unwrap();
        assert!(r.group(root).unwrap_err().to_string().contains("children"));
        let (r, _) = Reader::new(&bytes, "d").unwrap();
        assert!(r.data(Some(bytes.len() as u64 - 2)).is_err());
        assert!(r.group(3).is_err());
    }
}
