//! Line-oriented numeric text tables, shared by the trajectory, ground-truth and timestamp
//! readers: fields split on whitespace or commas, `#` comments, one optional header line.

use std::path::Path;

use crate::error::{Error, Result};
use crate::timestamp::{Decimal, Nanos, TimeUnit};

/// One data line of a text table.
#[derive(Debug, Clone)]
pub struct Record<'a> {
    /// Line number in the file, counted from 1.
    pub line: usize,
    /// The fields of the line, in order.
    pub fields: Vec<&'a str>,
}

/// Reads a whole text file, with an error naming the file when it is missing, unreadable
/// or not UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, "read", e))?;
    String::from_utf8(bytes).map_err(|e| {
        Error::file(
            path,
            format!(
                "expected a text file, found bytes that are not UTF-8 at byte {}",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Splits `text` into records: blank lines and lines starting with `#` or `%` are skipped,
/// and so is a first non-comment line whose first field is not a number (a CSV header).
pub fn records(text: &str) -> Vec<Record<'_>> {
    records_with(text, is_header)
}

/// [`records`] with another rule for the header lines skipped before the first record.
pub fn records_with(text: &str, header: impl Fn(&[&str]) -> bool) -> Vec<Record<'_>> {
    let mut out = Vec::new();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with('%') {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        if out.is_empty() && header(&fields) {
            continue;
        }
        out.push(Record {
            line: i + 1,
            fields,
        });
    }
    out
}

/// The header lines (comments and a non-numeric first line) before the first record,
/// joined; used to detect formats by their column names.
pub fn header_text(text: &str) -> String {
    let mut header = String::new();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for raw in text.lines() {
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        if line.starts_with('#') || line.starts_with('%') || is_header(&fields) {
            header.push_str(line);
            header.push('\n');
        } else {
            break;
        }
    }
    header
}

fn is_header(fields: &[&str]) -> bool {
    fields
        .first()
        .is_some_and(|f| f.parse::<f64>().is_err() && f.chars().any(|c| c.is_alphabetic()))
        && !fields
            .first()
            .is_some_and(|f| f.eq_ignore_ascii_case("nan") || f.eq_ignore_ascii_case("inf"))
}

impl Record<'_> {
    /// Checks that the record has at least `n` fields; `what` describes the expected layout.
    pub fn expect_at_least(&self, path: &Path, n: usize, what: &str) -> Result<()> {
        self.expect_fields(path, n, what, self.fields.len() >= n)
    }

    /// Checks that the record has exactly `n` fields.
    pub fn expect_exactly(&self, path: &Path, n: usize, what: &str) -> Result<()> {
        self.expect_fields(path, n, what, self.fields.len() == n)
    }

    fn expect_fields(&self, path: &Path, n: usize, what: &str, ok: bool) -> Result<()> {
        if ok {
            return Ok(());
        }
        let found = self.fields.len();
        Err(Error::line(
            path,
            self.line,
            format!(
                "expected {what} ({n} fields), found {found} field{}",
                if found == 1 { "" } else { "s" }
            ),
        ))
    }

    /// Parses field `index` (0-based) as a finite number; `name` is the column's name.
    pub fn number(&self, path: &Path, index: usize, name: &str) -> Result<f64> {
        let v = self.number_or_nan(path, index, name)?;
        if !v.is_finite() {
            return Err(Error::line(
                path,
                self.line,
                format!(
                    "column {} ({name}): expected a finite number, found {:?}",
                    index + 1,
                    self.fields[index]
                ),
            ));
        }
        Ok(v)
    }

    /// Parses field `index` as a number, allowing NaN and infinities.
    pub fn number_or_nan(&self, path: &Path, index: usize, name: &str) -> Result<f64> {
        let field = self.fields.get(index).ok_or_else(|| {
            Error::line(
                path,
                self.line,
                format!("column {} ({name}) is missing", index + 1),
            )
        })?;
        field.parse::<f64>().map_err(|_| {
            Error::line(
                path,
                self.line,
                format!(
                    "column {} ({name}): expected a number, found {field:?}",
                    index + 1
                ),
            )
        })
    }

    /// Field `index` as an exact decimal number (a timestamp's text, never through a float).
    pub fn decimal(&self, path: &Path, index: usize, name: &str) -> Result<Decimal> {
        let v = self.number_or_nan(path, index, name)?;
        let field = self.fields[index];
        Decimal::parse(field).ok_or_else(|| {
            let what = if v.is_finite() {
                "a plain decimal number"
            } else {
                "a finite number"
            };
            Error::line(
                path,
                self.line,
                format!(
                    "column {} ({name}): expected {what}, found {field:?}",
                    index + 1
                ),
            )
        })
    }

    /// Field `index`'s decimal `value` in `unit` as nanoseconds, with an error at this
    /// line when it is beyond [`Nanos::LIMIT`].
    pub fn nanos(
        &self,
        path: &Path,
        index: usize,
        value: &Decimal,
        unit: TimeUnit,
    ) -> Result<Nanos> {
        value.to_nanos(unit).ok_or_else(|| {
            Error::line(
                path,
                self.line,
                format!(
                    "column {}: timestamp {} {} is out of range (timestamps are limited to 4e9 s from 0)",
                    index + 1,
                    self.fields[index],
                    unit.symbol()
                ),
            )
        })
    }

    /// Parses the first `n` fields from `start` as finite numbers.
    pub fn numbers<const N: usize>(
        &self,
        path: &Path,
        start: usize,
        names: [&str; N],
    ) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for (k, name) in names.iter().enumerate() {
            out[k] = self.number(path, start + k, name)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_comments_headers_and_separators() {
        let text = "\u{feff}# comment\ntimestamp,x,y\n1, 2 ,3\n\n4\t5 6\r\n% matlab comment\n";
        let r = records(text);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].line, 3);
        assert_eq!(r[0].fields, vec!["1", "2", "3"]);
        assert_eq!(r[1].line, 5);
        assert_eq!(r[1].fields, vec!["4", "5", "6"]);
        assert!(header_text(text).contains("timestamp,x,y"));
    }

    #[test]
    fn number_errors_name_line_and_column() {
        let text = "1 2 x\n";
        let r = records(text);
        let e = r[0].number(Path::new("f.txt"), 2, "tz").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.txt:1: column 3 (tz): expected a number, found \"x\""
        );
        let r = records("1 nan\n");
        let e = r[0].number(Path::new("f.txt"), 1, "tx").unwrap_err();
        assert!(e.to_string().contains("expected a finite number"));
    }
}
