/**
 * The web app's layers (README, "Layout"): every import goes down, never up or sideways into
 * another page. core < runtime, view, export < pages/<page>; shared/ (the contract) is below all.
 */
import { readdirSync, readFileSync } from 'node:fs';
import { dirname, join, relative, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { ROOT } from './util';

const SRC = join(ROOT, 'web', 'src');

/** What each layer may import from (besides itself), and which packages. */
const ALLOWED: Record<string, { layers: string[]; packages: RegExp }> = {
  core: { layers: [], packages: /^ajv(\/|$)/ },
  runtime: { layers: ['core'], packages: /^onnxruntime-web/ },
  view: { layers: ['core'], packages: /^three(\/|$)/ },
  export: { layers: ['core'], packages: /^(fflate$|three(\/|$))/ },
  page: { layers: ['core', 'runtime', 'view', 'export'], packages: /^$/ },
};

/** "core", "runtime", "view", "export", or "pages/<name>"; null outside every layer. */
export function layerOf(path: string): string | null {
  const parts = relative(SRC, path).split(/[\\/]/);
  if (parts.length < 2) return null;
  if (parts[0] === 'pages') return parts.length >= 3 ? `pages/${parts[1]}` : null;
  return parts[0] in ALLOWED && parts[0] !== 'page' ? parts[0] : null;
}

/** Import specifiers of a module: static imports and re-exports, import('...') and new URL('...', import.meta.url). */
export function importsOf(text: string): string[] {
  const out: string[] = [];
  const patterns = [/\b(?:import|export)\s[^'"`;]*?from\s*['"]([^'"]+)['"]/g, /\bimport\s*['"]([^'"]+)['"]/g,
    /\bimport\(\s*['"]([^'"]+)['"]\s*\)/g, /new URL\(\s*['"]([^'"]+)['"]\s*,\s*import\.meta\.url/g];
  for (const re of patterns) for (const m of text.matchAll(re)) out.push(m[1]);
  return out;
}

/** Why `spec`, imported by the module at `from`, breaks the layering; null when it is allowed. */
export function violation(from: string, spec: string): string | null {
  const src = layerOf(from);
  if (!src) return `${relative(SRC, from)} is in no layer (core, runtime, view, export, pages/<page>)`;
  const rule = ALLOWED[src.startsWith('pages/') ? 'page' : src];
  if (!spec.startsWith('.')) {
    const pkg = spec.replace(/\?.*$/, '');
    return rule.packages.test(pkg) || src === 'runtime' && pkg.startsWith('onnxruntime-web-dist/')
      ? null : `${relative(SRC, from)} (${src}) imports the package ${spec}`;
  }
  const path = resolve(dirname(from), spec.replace(/\?.*$/, ''));
  if (!relative(join(ROOT, 'shared'), path).startsWith('..')) return null; // the contract (shared/) is below every layer
  const target = layerOf(path);
  if (target === src) return null;
  if (target && rule.layers.includes(target)) return null;
  return `${relative(SRC, from)} (${src}) imports ${spec} (${target ?? 'outside every layer'})`;
}

function modules(dir: string): string[] {
  return readdirSync(dir, { withFileTypes: true }).flatMap((d) =>
    d.isDirectory() ? modules(join(dir, d.name)) : /\.ts$/.test(d.name) ? [join(dir, d.name)] : []);
}

describe('web layers', () => {
  it('every module is in a layer and imports only from the layers below it', () => {
    const files = modules(SRC);
    expect(files.length).toBeGreaterThan(30);
    const problems = files.flatMap((f) => importsOf(readFileSync(f, 'utf8')).map((s) => violation(f, s)).filter((v) => v !== null));
    expect(problems).toEqual([]);
  });

  it('the check itself catches an upward import, a page importing another page and a stray package', () => {
    const at = (p: string) => join(SRC, p);
    expect(violation(at('core/loop.ts'), '../pages/crowd/placement')).toMatch(/core.*pages\/crowd/);
    expect(violation(at('runtime/worker.ts'), '../view/rig')).toMatch(/runtime.*view/);
    expect(violation(at('view/viewer.ts'), '../export/download')).toMatch(/view.*export/);
    expect(violation(at('pages/single/app.ts'), '../crowd/queue')).toMatch(/pages\/single.*pages\/crowd/);
    expect(violation(at('core/sampler.ts'), 'three')).toMatch(/package three/);
    expect(violation(at('main.ts'), './core/index')).toMatch(/in no layer/);
    expect(violation(at('pages/crowd/page.ts'), '../../view/viewer')).toBeNull();
    expect(importsOf("import type { A } from './a';\nexport * from './b';\nawait import('c');\nnew URL('./w.ts', import.meta.url)"))
      .toEqual(['./a', './b', 'c', './w.ts']);
  });
});
