// The solver in a Web Worker: the page sends commands and jobs, the worker (worker.ts, which
// only calls serveSolver) runs them in order on its own wasm instance and sends back one
// report per job, its arrays transferred rather than copied. The display loop's frames go
// one per job, two jobs in flight at most: the worker finds the next one waiting when it
// ends one (it never idles while the page draws), every display frame finds the newest
// state, and a slow solver falls into slow motion (frames owed are capped) rather than
// behind.

import type { HeartModel } from "../model/format";
import { CardiokinWasm, WasmError } from "../wasm/heart";
import { Command, INITIAL_JOB, Job, JobSpec, PageHost, Params, Report, SolverCore, SolverHost } from "./solver";

/** A Worker, a worker's global scope, or one end of a MessageChannel (the tests'). */
export interface Port {
  postMessage(message: unknown, transfer: Transferable[]): void;
  onmessage: ((e: MessageEvent) => void) | null;
}

type Request =
  | { type: "init"; module: WebAssembly.Module; model: HeartModel; params: Params }
  | { type: "command"; command: Command }
  | { type: "job"; job: Job };

type Reply =
  | { type: "ready"; report: Report }
  | { type: "report"; report: Report }
  | { type: "error"; id: number | null; message: string };

/** Display jobs sent and not yet reported, at most. */
const IN_FLIGHT = 2;
/** How long the worker may take to build its heart before the page solves on its own. */
const START_TIMEOUT_MS = 30_000;

function transferables(r: Report): Transferable[] {
  const arrays = [r.positions, r.times, r.volumes, ...(r.contraction ? [r.contraction] : [])];
  return arrays.map((a) => a.buffer);
}

/** The worker's side: one heart, built on "init", then commands and jobs in arrival order. */
export function serveSolver(port: Port): void {
  let core: SolverCore | null = null;
  let queue = Promise.resolve();
  const reply = (m: Reply) => port.postMessage(m, m.type === "error" ? [] : transferables(m.report));
  const handle = async (m: Request): Promise<void> => {
    try {
      if (m.type === "init") {
        core = new SolverCore(await CardiokinWasm.load(m.module), m.model, m.params);
        reply({ type: "ready", report: core.run(INITIAL_JOB) });
      } else if (!core) {
        throw new WasmError(`the solver worker got "${m.type}" before its heart was built`);
      } else if (m.type === "command") {
        core.apply(m.command);
      } else {
        reply({ type: "report", report: core.run(m.job) });
      }
    } catch (err) {
      reply({ type: "error", id: m.type === "job" ? m.job.id : null, message: err instanceof Error ? err.message : String(err) });
    }
  };
  port.onmessage = (e) => {
    const m = e.data as Request;
    queue = queue.then(() => handle(m));
  };
}

/** The page's side of the worker. */
export class WorkerHost implements SolverHost {
  readonly where = "worker";
  private nextId = 1;
  private readonly displayJobs = new Set<number>();
  /** Display frames asked for and not yet sent, and how the last request wanted them. */
  private owed = 0;
  private owedAs: JobSpec | null = null;
  private reports: Report[] = [];
  private readonly waiting = new Map<number, { resolve: () => void; reject: (e: Error) => void }>();
  private failure: Error | null = null;

  private constructor(private readonly port: Port, readonly initial: Report) {
    port.onmessage = (e) => this.receive(e.data as Reply);
  }

  /** Builds the heart in the worker behind `port`; rejects with the worker's error or on a timeout. */
  static start(port: Port, module: WebAssembly.Module, model: HeartModel, params: Params,
               timeoutMs = START_TIMEOUT_MS): Promise<WorkerHost> {
    return new Promise((resolve, reject) => {
      const timer = setTimeout(() => reject(new WasmError(`the solver worker did not start in ${timeoutMs / 1000} s`)),
        timeoutMs);
      port.onmessage = (e) => {
        clearTimeout(timer);
        const m = e.data as Reply;
        if (m.type === "ready") resolve(new WorkerHost(port, m.report));
        else reject(new WasmError(m.type === "error" ? m.message : `the solver worker sent "${m.type}" first`));
      };
      port.postMessage({ type: "init", module, model, params } satisfies Request, []);
    });
  }

  send(command: Command): void {
    this.port.postMessage({ type: "command", command } satisfies Request, []);
  }

  request(job: JobSpec, maxOwed: number): void {
    if (job.steps <= 0) return;
    this.owed = Math.min(maxOwed, this.owed + job.steps);
    this.owedAs = job;
    this.feed();
  }

  discard(): void {
    this.owed = 0;
  }

  /** Sends owed display frames, one per job, while fewer than IN_FLIGHT run. */
  private feed(): void {
    while (this.owed > 0 && this.owedAs && this.displayJobs.size < IN_FLIGHT && !this.failure) {
      this.displayJobs.add(this.post({ ...this.owedAs, steps: 1 }));
      this.owed--;
    }
  }

  run(job: JobSpec): Promise<void> {
    return new Promise((resolve, reject) => {
      this.waiting.set(this.post({ ...job, budgetMs: Infinity }), { resolve, reject });
    });
  }

  take(): Report[] {
    if (this.failure) throw this.failure;
    const r = this.reports;
    this.reports = [];
    return r;
  }

  private post(job: JobSpec): number {
    const id = this.nextId++;
    this.port.postMessage({ type: "job", job: { ...job, id } } satisfies Request, []);
    return id;
  }

  private receive(m: Reply): void {
    if (m.type === "ready") return;
    const id = m.type === "report" ? m.report.id : m.id;
    if (m.type === "report") this.reports.push(m.report);
    else this.failure ??= new WasmError(m.message);
    if (id !== null && this.displayJobs.delete(id)) this.feed();
    const w = id === null ? undefined : this.waiting.get(id);
    if (w) {
      this.waiting.delete(id!);
      if (m.type === "report") w.resolve();
      else w.reject(new WasmError(m.message));
    }
  }
}

/**
 * The solver in a new Web Worker, or on the page where workers are unavailable or fail to
 * start (the reason is returned for the notice).
 */
export async function startSolver(module: WebAssembly.Module, wasm: CardiokinWasm, model: HeartModel,
                                  params: Params, where: "worker" | "page"):
  Promise<{ host: SolverHost; notice: string | null }> {
  if (where === "page") return { host: new PageHost(wasm, model, params), notice: null };
  if (typeof Worker === "undefined") {
    return { host: new PageHost(wasm, model, params), notice: "no Web Workers here: the solver runs on the page" };
  }
  let worker: Worker | null = null;
  try {
    worker = new Worker(new URL("./worker.ts", import.meta.url), { type: "module" }); // may throw (a policy)
    const failed = new Promise<never>((_, reject) => {
      worker!.onerror = (e) => reject(new WasmError(`the solver worker failed to load: ${e.message || "no reason given"}`));
    });
    const host = await Promise.race([WorkerHost.start(worker, module, model, params), failed]);
    worker.onerror = null;
    return { host, notice: null };
  } catch (err) {
    worker?.terminate();
    const reason = err instanceof Error ? err.message : String(err);
    return { host: new PageHost(wasm, model, params), notice: `${reason}; the solver runs on the page` };
  }
}
