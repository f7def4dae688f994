#!/usr/bin/env node
// Independent check that a blockcopy recording opens in Foxglove's own MCAP reader.
//
//   node tools/mcap-check/check.mjs FILE.mcap
//
// Reads FILE with @mcap/core's McapIndexedReader (zstd chunks through @foxglove/wasm-zstd), then
// checks that every channel has a schema with encoding "jsonschema" whose data is JSON (and a
// JSON Schema that ajv's draft 2020-12 validator compiles), that every channel's message encoding
// is "json", and that every message's data is UTF-8 JSON that validates against its channel's
// schema. It also checks that the messages it read agree with the file's Statistics record.
// A channel whose schema is one of Foxglove's well-known types (a name "foxglove.X") is also
// checked against that type's official schema from the @foxglove/schemas package (not the copy
// the file carries): its schema must be the official one, and every message must validate.
//
// Prints one JSON line on stdout:
//   {"channels": n, "messages": n, "invalid": n, "schemas": [names], "statistics_message_count": n,
//    "chunk_compression": [names], "metadata": n, "attachments": n,
//    "foxglove": {"foxglove.X": messages checked against the official schema}}
// Exit 0: every check passed. Exit 1: the file opens but some check failed (the first few errors
// on stderr). Exit 2: usage error, or the file cannot be read as an indexed MCAP file (not MCAP,
// truncated, no summary section); no summary line is printed then.

import { open } from "node:fs/promises";
import { basename } from "node:path";

import { McapIndexedReader } from "@mcap/core";
import * as zstd from "@foxglove/wasm-zstd";
import Ajv2020 from "ajv/dist/2020.js";
import { isDeepStrictEqual } from "node:util";
import foxgloveSchemas from "@foxglove/schemas/jsonschema.js";

const MAX_REPORTED_ERRORS = 10;
const SCHEMA_ENCODING = "jsonschema";
const MESSAGE_ENCODING = "json";

/** An IReadable over a file handle, as McapIndexedReader wants. */
class FileReadable {
  constructor(handle, size) {
    this.handle = handle;
    this.fileSize = size;
  }

  async size() {
    return this.fileSize;
  }

  async read(offset, size) {
    if (offset + size > this.fileSize) {
      throw new Error(`read of ${size} bytes at ${offset} is past the end of the file (${this.fileSize} bytes)`);
    }
    const buffer = new Uint8Array(Number(size));
    let done = 0;
    while (done < buffer.length) {
      const { bytesRead } = await this.handle.read(buffer, done, buffer.length - done, Number(offset) + done);
      if (bytesRead === 0) {
        throw new Error(`unexpected end of file at ${Number(offset) + done}`);
      }
      done += bytesRead;
    }
    return buffer;
  }
}

class Problems {
  constructor() {
    this.count = 0;
    this.shown = [];
  }

  add(text) {
    this.count += 1;
    if (this.shown.length < MAX_REPORTED_ERRORS) {
      this.shown.push(text);
    }
  }
}

const utf8 = new TextDecoder("utf-8", { fatal: true });

function parseJson(bytes) {
  return JSON.parse(utf8.decode(bytes));
}

function describeAjvErrors(errors) {
  return (errors ?? [])
    .slice(0, 3)
    .map((e) => `${e.instancePath || "/"} ${e.message}${e.params ? " " + JSON.stringify(e.params) : ""}`)
    .join("; ");
}

/** Checks every schema and channel; returns a validator per channel id (null: channel unusable). */
function checkChannels(reader, ajv, problems) {
  const validatorsBySchemaId = new Map();
  for (const [id, schema] of reader.schemasById) {
    if (schema.encoding !== SCHEMA_ENCODING) {
      problems.add(`schema ${id} (${schema.name}): encoding ${JSON.stringify(schema.encoding)}, expected "${SCHEMA_ENCODING}"`);
      validatorsBySchemaId.set(id, null);
      continue;
    }
    let body;
    try {
      body = parseJson(schema.data);
    } catch (err) {
      problems.add(`schema ${id} (${schema.name}): data is not JSON (${err.message})`);
      validatorsBySchemaId.set(id, null);
      continue;
    }
    try {
      validatorsBySchemaId.set(id, ajv.compile(body));
    } catch (err) {
      problems.add(`schema ${id} (${schema.name}): not a valid JSON Schema (${err.message})`);
      validatorsBySchemaId.set(id, null);
    }
  }
  const validatorsByChannelId = new Map();
  for (const [id, channel] of reader.channelsById) {
    let validator = null;
    if (channel.schemaId === 0 || !reader.schemasById.has(channel.schemaId)) {
      problems.add(`channel ${id} (${channel.topic}): no schema (schema id ${channel.schemaId})`);
    } else {
      validator = validatorsBySchemaId.get(channel.schemaId) ?? null;
    }
    if (channel.messageEncoding !== MESSAGE_ENCODING) {
      problems.add(
        `channel ${id} (${channel.topic}): message encoding ${JSON.stringify(channel.messageEncoding)}, expected "${MESSAGE_ENCODING}"`,
      );
      validator = null;
    }
    validatorsByChannelId.set(id, validator);
  }
  return validatorsByChannelId;
}

async function checkFile(path) {
  let handle;
  try {
    handle = await open(path, "r");
  } catch (err) {
    return { unreadable: `${path}: cannot open (${err.message})` };
  }
  try {
    const { size } = await handle.stat();
    let reader;
    try {
      reader = await McapIndexedReader.Initialize({
        readable: new FileReadable(handle, BigInt(size)),
        decompressHandlers: { zstd: (data, decompressedSize) => zstd.decompress(data, Number(decompressedSize)) },
      });
    } catch (err) {
      return { unreadable: `${path}: not a readable indexed MCAP file (${err.message})` };
    }

    const problems = new Problems();
    const ajv = new Ajv2020({
      allErrors: false,
      strict: true,
      // Keep stdout for the one summary line: ajv's warnings go to stderr.
      logger: { log: console.error, warn: console.error, error: console.error },
    });
    const validators = checkChannels(reader, ajv, problems);
    // Foxglove's well-known types: the official schema of each, by channel.
    const official = new Map();
    const officialChecked = {};
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      if (schema === undefined || !schema.name.startsWith("foxglove.")) continue;
      const body = foxgloveSchemas[schema.name.slice("foxglove.".length)];
      if (body === undefined) {
        problems.add(`channel ${id} (${channel.topic}): ${schema.name} is not a Foxglove well-known schema`);
        continue;
      }
      let embedded = null;
      try {
        embedded = parseJson(schema.data);
      } catch {
        // reported by checkChannels
      }
      if (!isDeepStrictEqual(embedded, body)) {
        problems.add(`channel ${id} (${channel.topic}): its ${schema.name} schema is not @foxglove/schemas' own`);
      }
      official.set(id, { name: schema.name, validate: ajv.compile(body) });
      officialChecked[schema.name] = 0;
    }

    let messages = 0;
    let invalid = 0;
    const perChannel = new Map();
    try {
      for await (const message of reader.readMessages({ validateCrcs: true })) {
        messages += 1;
        perChannel.set(message.channelId, (perChannel.get(message.channelId) ?? 0) + 1);
        const channel = reader.channelsById.get(message.channelId);
        const where = `${channel?.topic ?? `channel ${message.channelId}`} sequence ${message.sequence}`;
        const validate = validators.get(message.channelId);
        let value;
        try {
          value = parseJson(message.data);
        } catch (err) {
          invalid += 1;
          problems.add(`${where}: data is not UTF-8 JSON (${err.message})`);
          continue;
        }
        if (validate === undefined) {
          invalid += 1;
          problems.add(`${where}: message on a channel the summary does not list`);
        } else if (validate === null) {
          invalid += 1;
          problems.add(`${where}: channel has no usable JSON schema`);
        } else if (!validate(value)) {
          invalid += 1;
          problems.add(`${where}: does not match its schema: ${describeAjvErrors(validate.errors)}`);
        }
        const foxglove = official.get(message.channelId);
        if (foxglove !== undefined) {
          officialChecked[foxglove.name] += 1;
          if (!foxglove.validate(value)) {
            invalid += 1;
            problems.add(`${where}: not a valid ${foxglove.name}: ${describeAjvErrors(foxglove.validate.errors)}`);
          }
        }
      }
    } catch (err) {
      return { unreadable: `${path}: reading messages failed after ${messages} (${err.message})` };
    }

    let metadata = 0;
    let attachments = 0;
    try {
      for await (const _ of reader.readMetadata()) metadata += 1;
      for await (const _ of reader.readAttachments({ validateCrcs: true })) attachments += 1;
    } catch (err) {
      return { unreadable: `${path}: reading metadata or attachments failed (${err.message})` };
    }

    const statistics = reader.statistics;
    if (statistics === undefined) {
      problems.add("the summary has no Statistics record");
    } else {
      if (statistics.messageCount !== BigInt(messages)) {
        problems.add(`Statistics counts ${statistics.messageCount} messages, the reader found ${messages}`);
      }
      for (const [channelId, count] of statistics.channelMessageCounts) {
        const found = perChannel.get(channelId) ?? 0;
        if (count !== BigInt(found)) {
          const topic = reader.channelsById.get(channelId)?.topic ?? `channel ${channelId}`;
          problems.add(`Statistics counts ${count} messages on ${topic}, the reader found ${found}`);
        }
      }
    }

    const schemaNames = [...new Set([...reader.schemasById.values()].map((s) => s.name))].sort();
    return {
      summary: {
        channels: reader.channelsById.size,
        messages,
        invalid,
        schemas: schemaNames,
        chunk_compression: [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort(),
        statistics_message_count: statistics === undefined ? null : Number(statistics.messageCount),
        metadata,
        attachments,
        foxglove: officialChecked,
      },
      problems,
    };
  } finally {
    await handle.close();
  }
}

async function main(argv) {
  if (argv.length !== 1 || argv[0].startsWith("-")) {
    process.stderr.write(`usage: node ${basename(process.argv[1])} FILE.mcap\n`);
    return 2;
  }
  await zstd.isLoaded;
  const result = await checkFile(argv[0]);
  if (result.unreadable !== undefined) {
    process.stderr.write(`error: ${result.unreadable}\n`);
    return 2;
  }
  process.stdout.write(JSON.stringify(result.summary) + "\n");
  const { problems } = result;
  if (problems.count === 0) {
    return 0;
  }
  for (const text of problems.shown) {
    process.stderr.write(`error: ${text}\n`);
  }
  if (problems.count > problems.shown.length) {
    process.stderr.write(`error: ... and ${problems.count - problems.shown.length} more\n`);
  }
  return 1;
}

process.exitCode = await main(process.argv.slice(2));
