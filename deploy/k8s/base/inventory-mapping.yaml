# rackscan-inventory-mapping: gRPC 50053, metrics 9153, SQLite database on the PVC inventory-db. Config: the image's /etc/rackscan/ copy of deploy/config/inventory_mapping.pbtxt.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: inventory-mapping
  labels: { app.kubernetes.io/name: inventory-mapping }
spec:
  # One SQLite writer: never two pods on the volume, not even during a rollout.
  replicas: 1
  strategy: { type: Recreate }
  selector:
    matchLabels: { app.kubernetes.io/name: inventory-mapping }
  template:
    metadata:
      labels: { app.kubernetes.io/name: inventory-mapping }
    spec:
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      terminationGracePeriodSeconds: 15
      containers:
        - name: inventory-mapping
          image: rackscan-inventory-mapping:latest
          imagePullPolicy: IfNotPresent
          command: ["rackscan-inventory-mapping"]
          args: ["--config", "/etc/rackscan/inventory_mapping.pbtxt", "--listen", "0.0.0.0:50053", "--metrics", "0.0.0.0:9153"]
          ports:
            - { name: grpc, containerPort: 50053, protocol: TCP }
            - { name: metrics, containerPort: 9153, protocol: TCP }
          startupProbe:
            grpc: { port: 50053 }
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            grpc: { port: 50053 }
            periodSeconds: 5
          livenessProbe:
            grpc: { port: 50053 }
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: { cpu: 500m, memory: 1Gi }
            limits: { cpu: 2, memory: 3Gi }
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: [ALL] }
          volumeMounts:
            - { name: tmp, mountPath: /tmp }
            - { name: data, mountPath: /var/lib/rackscan }
      volumes:
        - name: tmp
          emptyDir: { medium: Memory, sizeLimit: 64Mi }
        - name: data
          persistentVolumeClaim: { claimName: inventory-db }
---
apiVersion: v1
kind: Service
metadata:
  name: inventory-mapping
  labels: { app.kubernetes.io/name: inventory-mapping }
spec:
  selector: { app.kubernetes.io/name: inventory-mapping }
  ports:
    - { name: grpc, port: 50053, targetPort: grpc, protocol: TCP, appProtocol: grpc }
    - { name: metrics, port: 9153, targetPort: metrics, protocol: TCP, appProtocol: http }
