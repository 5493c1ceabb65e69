//! A DBoW2 vocabulary of binary ORB descriptors (Gálvez-López and Tardós, "Bags of binary
//! words for fast place recognition in image sequences", IEEE T-RO 2012): a tree of `k`
//! branches and `L` levels whose leaves are the words, each with its IDF weight; read and
//! written in the text format of ORB-SLAM's `ORBvoc.txt`:
//!
//! ```text
//! k L scoring weighting          e.g. "10 6  0 0": L1 scoring, TF-IDF weighting
//! parent is_leaf d0 ... d31 weight   one line per node; node ids 1, 2, ... in line order
//! ```
//!
//! The root (node 0) is implicit; a node's children are in the order of their lines, and
//! words are numbered in the order of the leaf lines.

use std::path::Path;

use crate::orb::brief::{Descriptor, hamming};
use submerge_core::error::{Error, Result};
use submerge_core::input::text::read_text;

/// One node of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The parent's id (the root is its own parent).
    pub parent: usize,
    /// The children's ids, in file order.
    pub children: Vec<usize>,
    /// The cluster centre.
    pub descriptor: Descriptor,
    /// The IDF weight (leaves).
    pub weight: f64,
    /// The word id, for leaves.
    pub word: Option<usize>,
}

impl Node {
    /// The root: its own parent, no centre, no word.
    pub fn root() -> Self {
        Node {
            parent: 0,
            children: Vec::new(),
            descriptor: [0; 32],
            weight: 0.0,
            word: None,
        }
    }
}

/// A vocabulary tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Vocabulary {
    /// Branching factor.
    pub k: usize,
    /// Depth.
    pub levels: usize,
    /// All nodes; node 0 is the root.
    pub nodes: Vec<Node>,
    /// The node of each word.
    pub words: Vec<usize>,
}

impl Vocabulary {
    /// The word of a descriptor and its weight: down the tree, at each level to the child
    /// with the smallest Hamming distance (the first of equals).
    pub fn word_of(&self, d: &Descriptor) -> (usize, f64) {
        let mut node = 0;
        while !self.nodes[node].children.is_empty() {
            let mut best = (u32::MAX, node);
            for &c in &self.nodes[node].children {
                let dist = hamming(d, &self.nodes[c].descriptor);
                if dist < best.0 {
                    best = (dist, c);
                }
            }
            node = best.1;
        }
        match self.nodes[node].word {
            Some(w) => (w, self.nodes[node].weight),
            // An inner node without children (a degenerate file): no word.
            None => (usize::MAX, 0.0),
        }
    }

    /// Number of words.
    pub fn len(&self) -> usize {
        self.words.len()
    }

    /// True for a vocabulary without words.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// Reads the text format (see the module).
    pub fn read(path: &Path) -> Result<Vocabulary> {
        let text = read_text(path)?;
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines
            .next()
            .ok_or_else(|| Error::file(path, "expected a DBoW2 vocabulary, found an empty file"))?;
        let (k, levels) = read_header(path, header)?;
        let mut nodes = vec![Node::root()];
        let mut words = Vec::new();
        for (i, line) in lines {
            let mut node = read_node(path, i + 1, line, nodes.len())?;
            let id = nodes.len();
            nodes[node.parent].children.push(id);
            if node.word.is_some() {
                words.push(id);
                node.word = Some(words.len() - 1);
            }
            nodes.push(node);
        }
        if words.is_empty() {
            return Err(Error::file(path, "expected leaf nodes (words), found none"));
        }
        Ok(Vocabulary {
            k,
            levels,
            nodes,
            words,
        })
    }

    /// The text format, nodes in the order DBoW2 writes them ([`Vocabulary::node_order`]),
    /// weights in their shortest exact form (DBoW2 writes six digits).
    pub fn to_text(&self) -> String {
        let v = self.renumbered();
        let mut s = format!("{} {}  0 0\n", v.k, v.levels);
        for n in &v.nodes[1..] {
            s.push_str(&format!("{} {} ", n.parent, u8::from(n.word.is_some())));
            for b in &n.descriptor {
                s.push_str(&format!("{b} "));
            }
            s.push_str(&format!(" {}\n", n.weight));
        }
        s
    }

    /// The order DBoW2 writes nodes in: a stack from the root; each popped node's children
    /// are written in order and the inner ones pushed.
    pub fn node_order(&self) -> Vec<usize> {
        let mut out = Vec::with_capacity(self.nodes.len() - 1);
        let mut stack = vec![0usize];
        while let Some(p) = stack.pop() {
            for &c in &self.nodes[p].children {
                out.push(c);
                if !self.nodes[c].children.is_empty() {
                    stack.push(c);
                }
            }
        }
        out
    }

    /// The vocabulary with its nodes renumbered in file order (what reading the text back
    /// gives).
    pub fn renumbered(&self) -> Vocabulary {
        let order = self.node_order();
        let mut new_id = vec![0usize; self.nodes.len()];
        for (k, &old) in order.iter().enumerate() {
            new_id[old] = k + 1;
        }
        let mut nodes = vec![Node::root()];
        let mut words = Vec::new();
        for &old in &order {
            let n = &self.nodes[old];
            let parent = new_id[n.parent];
            let id = nodes.len();
            nodes[parent].children.push(id);
            let word = n.word.map(|_| {
                words.push(id);
                words.len() - 1
            });
            nodes.push(Node {
                parent,
                children: Vec::new(),
                descriptor: n.descriptor,
                weight: n.weight,
                word,
            });
        }
        Vocabulary {
            k: self.k,
            levels: self.levels,
            nodes,
            words,
        }
    }
}
/// A whole number in field `what` of line `line`.
fn whole_number(path: &Path, line: usize, s: &str, what: &str) -> Result<usize> {
    s.parse().map_err(|_| {
        Error::line(
            path,
            line,
            format!("{what}: expected a whole number, found {s:?}"),
        )
    })
}

/// The header line `k L scoring weighting`: `(k, L)`, with L1 scoring and TF-IDF.
fn read_header(path: &Path, header: &str) -> Result<(usize, usize)> {
    let head: Vec<&str> = header.split_whitespace().collect();
    if head.len() != 4 {
        return Err(Error::line(
            path,
            1,
            format!("expected the header \"k L scoring weighting\", found {header:?}"),
        ));
    }
    let number = |s: &str, what: &str| whole_number(path, 1, s, what);
    let (k, levels) = (number(head[0], "k")?, number(head[1], "L")?);
    let (scoring, weighting) = (number(head[2], "scoring")?, number(head[3], "weighting")?);
    if scoring != 0 || weighting != 0 {
        return Err(Error::line(
            path,
            1,
            format!(
                "scoring {scoring} and weighting {weighting}: only L1 scoring (0) and TF-IDF weighting (0), as ORB-SLAM uses, are supported"
            ),
        ));
    }
    Ok((k, levels))
}

/// Node line `n` (`parent is_leaf d0 .. d31 weight`) of a vocabulary that has `known`
/// nodes so far; a leaf's `word` is `Some` (numbered by the caller).
fn read_node(path: &Path, n: usize, line: &str, known: usize) -> Result<Node> {
    let bad = |what: String| Error::line(path, n, what);
    let f: Vec<&str> = line.split_whitespace().collect();
    if f.len() != 35 {
        return Err(bad(format!(
            "expected 35 fields (parent, is_leaf, 32 descriptor bytes, weight), found {}",
            f.len()
        )));
    }
    let parent = whole_number(path, n, f[0], "parent")
        .map_err(|_| bad(format!("parent: expected a node id, found {:?}", f[0])))?;
    if parent >= known {
        return Err(bad(format!(
            "parent {parent}: expected an earlier node (0..{})",
            known - 1
        )));
    }
    let leaf = match f[1] {
        "0" => false,
        "1" => true,
        other => return Err(bad(format!("is_leaf: expected 0 or 1, found {other:?}"))),
    };
    let mut descriptor = [0u8; 32];
    for (b, s) in descriptor.iter_mut().zip(&f[2..34]) {
        *b = s
            .parse()
            .map_err(|_| bad(format!("expected a descriptor byte 0..255, found {s:?}")))?;
    }
    let weight: f64 = f[34]
        .parse()
        .ok()
        .filter(|w: &f64| w.is_finite())
        .ok_or_else(|| {
            bad(format!(
                "weight: expected a finite number, found {:?}",
                f[34]
            ))
        })?;
    Ok(Node {
        parent,
        children: Vec::new(),
        descriptor,
        weight,
        word: leaf.then_some(0),
    })
}
