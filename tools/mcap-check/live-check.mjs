#!/usr/bin/env node
// Connects to a blockcopy live view with Foxglove's own WebSocket protocol client
// (@foxglove/ws-protocol, over the `ws` package), as the Foxglove app does, and reports what it saw.
//
//   node live-check.mjs URL SECONDS [--subscribe TOPIC_SUBSTRING]... [--call SERVICE[=TEXT]]...
//
// Subscribes to every advertised channel whose topic contains one of the --subscribe strings
// (every channel without any), counts the messages of each over SECONDS after the first message
// arrives, parses each as JSON, and calls each --call service (at the half-way point) with
// {"text": TEXT}. Prints one JSON line to stdout:
//   {"server": {...}, "channels": {topic: {schema, messages, rate_hz, invalid, first_ns, last_ns}},
//    "services": [names], "calls": {name: reply or {"failure": message}}, "time_messages": N}
// Exit 0, or 2 when it cannot connect.

import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;

const [url, secondsText, ...rest] = process.argv.slice(2);
const seconds = Number(secondsText);
if (!url || !(seconds > 0)) {
  console.error("usage: node live-check.mjs URL SECONDS [--subscribe TOPIC]... [--call SERVICE[=TEXT]]...");
  process.exit(2);
}
const wanted = [];
const calls = [];
for (let i = 0; i < rest.length; i += 2) {
  if (rest[i] === "--subscribe") wanted.push(rest[i + 1]);
  else if (rest[i] === "--call") calls.push(rest[i + 1]);
}

// The SDK's server speaks "foxglove.sdk.v1", the same protocol as "foxglove.websocket.v1" under a
// new name (foxglove/ws-protocol#916 lets the client take the subprotocol its socket offers).
const SUBPROTOCOLS = ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL];
const client = new FoxgloveClient({ ws: new WebSocket(url, SUBPROTOCOLS) });
const channels = new Map(); // subscription id -> {topic, schema, messages, invalid}
const services = new Map(); // name -> id
const callResults = {};
const pendingCalls = new Map(); // call id -> name
let server = null;
let timeMessages = 0;
let firstAt = null;
const decoder = new TextDecoder();

const finish = () => {
  const elapsed = firstAt === null ? 0 : (performance.now() - firstAt) / 1000;
  const out = {};
  for (const ch of channels.values()) {
    out[ch.topic] = {
      schema: ch.schema,
      messages: ch.messages,
      rate_hz: elapsed > 0 ? ch.messages / elapsed : 0,
      invalid: ch.invalid,
      first_ns: ch.first,
      last_ns: ch.last,
    };
  }
  console.log(
    JSON.stringify({
      server,
      channels: out,
      services: [...services.keys()].sort(),
      calls: callResults,
      time_messages: timeMessages,
      seconds: elapsed,
    }),
  );
  client.close();
  process.exit(0);
};

const callServices = () => {
  let callId = 1;
  for (const spec of calls) {
    const cut = spec.indexOf("=");
    const [name, text] = cut < 0 ? [spec, ""] : [spec.slice(0, cut), spec.slice(cut + 1)];
    const id = services.get(name);
    if (id === undefined) {
      callResults[name] = { failure: "not advertised" };
      continue;
    }
    pendingCalls.set(callId, name);
    client.sendServiceCallRequest({
      serviceId: id,
      callId,
      encoding: "json",
      data: new TextEncoder().encode(JSON.stringify({ text })),
    });
    callId += 1;
  }
};

client.on("error", (err) => {
  console.error(`live-check: ${url}: ${err?.message ?? err}`);
  process.exit(2);
});
client.on("serverInfo", (info) => {
  server = { name: info.name, capabilities: info.capabilities, sessionId: info.sessionId ?? null };
});
client.on("advertise", (advertised) => {
  for (const ch of advertised) {
    if (wanted.length > 0 && !wanted.some((w) => ch.topic.includes(w))) continue;
    const sub = client.subscribe(ch.id);
    channels.set(sub, { topic: ch.topic, schema: ch.schemaName, messages: 0, invalid: 0, first: null, last: null });
  }
});
client.on("advertiseServices", (advertised) => {
  for (const s of advertised) services.set(s.name, s.id);
});
client.on("time", () => {
  timeMessages += 1;
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(subscriptionId);
  if (ch === undefined) return;
  if (firstAt === null) {
    firstAt = performance.now();
    setTimeout(callServices, (seconds * 1000) / 2);
    setTimeout(finish, seconds * 1000);
  }
  ch.messages += 1;
  const t = Number(timestamp); // the message's log time: session ns (exact below 2^53 ns, 104 days)
  if (ch.first === null) ch.first = t;
  ch.last = t;
  try {
    JSON.parse(decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)));
  } catch {
    ch.invalid += 1;
  }
});
client.on("serviceCallResponse", ({ callId, data }) => {
  const name = pendingCalls.get(callId);
  if (name === undefined) return;
  callResults[name] = JSON.parse(decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)));
});
client.on("serviceCallFailure", ({ callId, message }) => {
  const name = pendingCalls.get(callId);
  if (name !== undefined) callResults[name] = { failure: message };
});
// Nothing at all within a minute: report what there is (no messages).
setTimeout(() => {
  if (firstAt === null) finish();
}, 60_000);
