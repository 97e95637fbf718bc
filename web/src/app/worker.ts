// The solver worker's entry point (see workerHost.ts): it serves the page that started it.
import { Port, serveSolver } from "./workerHost";

serveSolver(self as unknown as Port);
