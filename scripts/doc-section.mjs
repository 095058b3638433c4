/**
 * writeSection(out, section, body): replace the "## ..." section `section` of the markdown file
 * `out` with `body` (or append it), atomically; the benchmark scripts write docs/benchmarks.md so.
 */
import { existsSync, readFileSync, renameSync, writeFileSync } from 'node:fs';

export function writeSection(out, section, body) {
  const text = existsSync(out) ? readFileSync(out, 'utf8') : '# Benchmarks\n';
  const block = `${section}\n\n${body.trim()}\n`;
  const re = new RegExp(`^${section.replace(/[()]/g, '\\$&')}\\n[\\s\\S]*?(?=^## |(?![\\s\\S]))`, 'm');
  const next = re.test(text) ? text.replace(re, `${block}\n`).trimEnd() + '\n' : `${text.trimEnd()}\n\n${block}`;
  writeFileSync(`${out}.tmp`, next);
  renameSync(`${out}.tmp`, out);
}
