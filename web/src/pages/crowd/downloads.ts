/**
 * The crowd page's downloads: the selected agent as BVH or GLB, and the whole crowd as a zip of
 * BVH files or of GLB files (export/crowd.ts, export/crowdGlb.ts), with the export options. A
 * failure goes to the page's error panel through the host's `fail`.
 */
import type { Manifest } from '../../core/index';
import { agentBvh, agentFileName, crowdZip } from '../../export/crowd';
import { crowdGlbZip, agentGlb } from '../../export/crowdGlb';
import { saveBytes, saveText } from '../../export/download';
import { exportOptions } from '../../view/exportControls';
import { $ } from '../../view/ui';
import type { Agent } from './agents';

/** What the downloads read from the page, when asked. */
export interface DownloadsHost {
  manifest(): Manifest | null;
  /** Every agent slot of the crowd, null while its motion has not arrived. */
  agents(): (Agent | null)[];
  /** The selected agent's index, or null. */
  selected(): number | null;
  fail(headline: string, e: unknown): void;
}

export class CrowdDownloads {
  constructor(private host: DownloadsHost) {}

  downloadAgent(): void {
    const all = this.host.agents(), m = this.host.manifest(), i = this.host.selected(), agent = i === null ? null : all[i];
    if (!agent || !m) return;
    try {
      const opts = exportOptions();
      saveText(agentBvh(m, agent, opts), agentFileName(m.name, agent.spec, m.frame_time, all.length, 'bvh', opts));
    } catch (e) {
      this.host.fail('Could not write the BVH file', e);
    }
  }

  downloadZip(): void {
    const m = this.host.manifest(), all = this.host.agents();
    if (!m) return;
    try {
      const agents = all.filter((g): g is Agent => !!g);
      const bytes = crowdZip(m, agents, all.length, undefined, exportOptions());
      const url = URL.createObjectURL(new Blob([bytes as BlobPart], { type: 'application/zip' }));
      const a = document.createElement('a');
      a.href = url;
      a.download = `${m.name.replace(/[^A-Za-z0-9_-]+/g, '_')}_crowd_seed${agents[0]?.spec.seed ?? 0}_${agents.length}.zip`;
      document.body.appendChild(a);
      a.click();
      a.remove();
      setTimeout(() => URL.revokeObjectURL(url), 10_000);
    } catch (e) {
      this.host.fail('Could not write the crowd zip', e);
    }
  }

  /** As GLB: the selected agent (one file), or with `whole` the crowd (a zip of one per agent, export/crowdGlb.ts). */
  async downloadGlb(whole: boolean): Promise<void> {
    const m = this.host.manifest(), i = this.host.selected(), opts = exportOptions();
    if (!m) return;
    const btn = $<HTMLButtonElement>(whole ? 'download-zip-glb' : 'agent-download-glb'), label = btn.textContent;
    btn.disabled = true;
    btn.textContent = 'Writing…';
    try {
      const all = this.host.agents();
      if (whole) {
        const agents = all.filter((g): g is Agent => !!g);
        const name = `${m.name.replace(/[^A-Za-z0-9_-]+/g, '_')}_crowd_seed${agents[0]?.spec.seed ?? 0}_${agents.length}_glb.zip`;
        saveBytes(await crowdGlbZip(m, agents, all.length, opts) as BlobPart, name, 'application/zip');
      } else {
        const agent = i === null ? null : all[i];
        if (agent) saveBytes(await agentGlb(m, agent, all.length, opts), agentFileName(m.name, agent.spec, m.frame_time, this.host.agents().length, 'glb', opts), 'model/gltf-binary');
      }
    } catch (e) {
      this.host.fail(whole ? 'Could not write the crowd GLB zip' : 'Could not write the GLB file', e);
    } finally {
      btn.textContent = label;
      btn.disabled = false;
    }
  }
}
