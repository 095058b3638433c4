/** Shared helpers of the vitest suites: golden vectors from shared/vectors/ and closeness checks. */
import { existsSync, readFileSync } from 'node:fs';
import { dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, it } from 'vitest';

export const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
/** shared/vectors/, or HERD_VECTORS (a folder `python -m trainer vectors --out DIR` wrote) while developing. */
export const VECTORS = process.env.HERD_VECTORS ? resolve(process.env.HERD_VECTORS) : resolve(ROOT, 'shared', 'vectors');
export const BVH_DIR = resolve(ROOT, '..', 'shared', 'bvh');

/**
 * A describe() block over one golden vector file; when the file is missing it holds a single
 * failing test that says how to write it, and the other suites of the test file still run.
 */
export function goldenSuite(name: string, body: (doc: any) => void): void {
  describe(`golden vectors (shared/vectors/${name})`, () => {
    const path = resolve(VECTORS, name);
    if (!existsSync(path)) {
      it(`${name} exists`, () => {
        throw new Error(`${path} is missing: run .venv/bin/python -m trainer vectors`);
      });
      return;
    }
    body(JSON.parse(readFileSync(path, 'utf8')));
  });
}

/** Nested arrays of numbers flattened in C order. */
export function flat(a: unknown): number[] {
  const out: number[] = [];
  const walk = (v: unknown) => {
    if (Array.isArray(v)) v.forEach(walk);
    else out.push(v as number);
  };
  walk(a);
  return out;
}

/** Largest |a[i] - b[i]|; throws when the lengths differ. */
export function maxAbsDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  if (a.length !== b.length) throw new Error(`length ${a.length} vs ${b.length}`);
  let m = 0;
  for (let i = 0; i < a.length; i++) {
    const d = Math.abs(a[i] - b[i]);
    if (!(d <= m)) m = Number.isNaN(d) ? Infinity : d;
  }
  return m;
}

/** Fails with the worst index and both values when a and b differ by more than tol anywhere. */
export function expectClose(actual: ArrayLike<number>, expected: ArrayLike<number>, tol: number, what: string): void {
  if (actual.length !== expected.length) throw new Error(`${what}: ${actual.length} values, expected ${expected.length}`);
  let worst = -1, wd = 0;
  for (let i = 0; i < actual.length; i++) {
    const d = Math.abs(actual[i] - expected[i]);
    if (!(d <= wd)) { wd = Number.isNaN(d) ? Infinity : d; worst = i; }
  }
  if (wd > tol) throw new Error(`${what}: element ${worst} is ${actual[worst]}, expected ${expected[worst]} (|diff| ${wd} > ${tol})`);
}
